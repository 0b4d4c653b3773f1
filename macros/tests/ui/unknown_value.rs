use sphdsl_macros::sph_ops;

sph_ops! {
    fields { x: vecd, h: scalar, m: scalar }

    loop density {
        effect form: plain | weighted;

        op density if form == squared {
            out rho: scalar;
            sum rho += m[b] * W(h[a]);
        }
    }
}

fn main() {}
