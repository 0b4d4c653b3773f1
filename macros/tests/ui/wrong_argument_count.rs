use sphdsl_macros::sph_ops;

sph_ops! {
    fields { x: vecd, h: scalar, m: scalar, v: vec3 }

    loop force {
        op continuity {
            out drhodt: scalar;
            sum drhodt += m[b] * dot(v[a] - v[b]);
        }
    }
}

fn main() {}
