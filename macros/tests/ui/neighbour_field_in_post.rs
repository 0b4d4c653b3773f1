use sphdsl_macros::sph_ops;

sph_ops! {
    fields { x: vecd, h: scalar, m: scalar }

    loop density {
        op density {
            out rho: scalar;
            sum rho += m[b] * W(h[a]);
            post rho = rho + m[b] * W0(h[a]);
        }
    }
}

fn main() {}
