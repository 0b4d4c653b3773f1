use sphdsl_macros::sph_ops;

sph_ops! {
    fields { x: vecd, h: scalar, m: scalar, v: vec3 }

    loop force {
        op bad {
            out s: scalar;
            sum s += m[b] * (v[a] * v[b]) * W(h[a]);
        }
    }
}

fn main() {}
