use sphdsl_macros::sph_ops;

sph_ops! {
    fields { x: vecd, h: scalar, m: scalar }

    loop force(dims = [2]) {
        op vertical {
            out s: scalar;
            sum s += m[b] * gradW(h[a]).z;
        }
    }
}

fn main() {}
