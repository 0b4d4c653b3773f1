use sphdsl_macros::sph_ops;

sph_ops! {
    fields { x: vecd, h: scalar, m: scalar, P: scalar, rho: scalar }

    loop force {
        op pressure_force {
            out dvdt: vec3;
            let p(s) = P[s] / rho[s]^2 + q(s);
            let q(s) = 0.5 * p(s);
            sum dvdt -= m[b] * (p(a) * gradW(h[a]) + p(b) * gradW(h[b]));
        }
    }
}

fn main() {}
