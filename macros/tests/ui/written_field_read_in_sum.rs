use sphdsl_macros::sph_ops;

sph_ops! {
    fields { x: vecd, h: scalar, m: scalar, rho: scalar }

    loop density {
        op density {
            out rho: scalar;
            sum rho += m[b] / rho[b] * W(h[a]);
        }
    }
}

fn main() {}
