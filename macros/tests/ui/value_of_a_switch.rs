use sphdsl_macros::sph_ops;

sph_ops! {
    fields { x: vecd, h: scalar, m: scalar }

    loop density {
        effect mhd;

        op density if mhd == on {
            out rho: scalar;
            sum rho += m[b] * W(h[a]);
        }
    }
}

fn main() {}
