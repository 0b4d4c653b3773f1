use sphdsl_macros::sph_ops;

sph_ops! {
    fields { m: scalar }

    local self_density {
        op density {
            out rho: scalar;
            post rho = m[a] * W0(h[a]);
        }
    }
}

fn main() {}
