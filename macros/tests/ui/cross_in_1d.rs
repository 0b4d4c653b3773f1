use sphdsl_macros::sph_ops;

sph_ops! {
    fields { x: vecd, h: scalar, m: scalar }

    loop force(dims = [1, 2, 3]) {
        op torque {
            out t: vec3;
            sum t += m[b] * cross(dx, gradW(h[a]));
        }
    }
}

fn main() {}
