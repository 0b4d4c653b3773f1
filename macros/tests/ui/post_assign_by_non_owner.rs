use sphdsl_macros::sph_ops;

sph_ops! {
    fields { x: vecd, h: scalar, m: scalar }

    loop density {
        op density {
            out rho: scalar;
            sum rho += m[b] * W(h[a]);
        }
        op self_term {
            out w0: scalar;
            post w0 = W0(h[a]);
            post rho = rho + m[a] * w0;
        }
    }
}

fn main() {}
