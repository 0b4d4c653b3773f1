use sphdsl_macros::sph_ops;

sph_ops! {
    fields { x: vecd, h: scalar, m: scalar, rho: scalar, P: scalar }

    loop force {
        op pressure {
            out dvdt: vec3;
            sum dvdt -= m[b] * P[a] / rho[a]^1.5 * gradW(h[a]);
        }
    }
}

fn main() {}
