use sphdsl_macros::sph_ops;

sph_ops! {
    fields { x: vecd, h: scalar, m: scalar }

    loop force {
        op bad {
            out s: scalar;
            sum s += dot(m[b], gradW(h[a]));
        }
    }
}

fn main() {}
