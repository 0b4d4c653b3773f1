use sphdsl_macros::sph_ops;

sph_ops! {
    fields { x: vecd, h: scalar, m: scalar }

    loop density {
        effect gather;
        effect scatter;

        op density_gather if gather {
            out rho: scalar;
            sum rho += m[b] * W(h[a]);
        }
        op density_scatter if scatter {
            out rho: scalar;
            sum rho += m[b] * W(h[b]);
        }
    }
}

fn main() {}
