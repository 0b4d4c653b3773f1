use sphdsl_macros::sph_ops;

sph_ops! {
    fields { m: scalar, u: scalar }

    local update {
        op first {
            out p: scalar;
            post p = m[a] * q;
        }
        op second {
            out q: scalar;
            post q = u[a] + p;
        }
    }
}

fn main() {}
