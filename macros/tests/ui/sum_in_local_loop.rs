use sphdsl_macros::sph_ops;

sph_ops! {
    fields { m: scalar, u: scalar }

    local update {
        op energy {
            out e: scalar;
            sum e += m[a] * u[a];
        }
    }
}

fn main() {}
