//! The compiler's stages on small modules, without the proc-macro: fusion shares kernel
//! evaluations and subexpressions, a-only factors are hoisted, absent effects leave no code.
use sphdsl::{compile, show_loop};

const SRC: &str = r#"
fields { x: vecd, h: scalar, m: scalar, rho: scalar, P: scalar, B: vec3, eta: scalar }
loop demo {
    effect mhd;
    /// pressure force
    op pressure {
        out dvdt: vec3;
        let p(s) = P[s] / rho[s]^2;
        sum dvdt -= m[b] * (p(a) * gradW(h[a]) + p(b) * gradW(h[b]));
    }
    /// a magnetic term
    op magnetic if mhd {
        sum dvdt += m[b] * eta[b] * dot(B[a], gradW(h[a])) * B[a];
    }
    /// density-like sum sharing the kernel at h_a
    op dens {
        out s: scalar;
        sum s += m[b] * W(h[a]);
    }
}
"#;

fn pair_body(code: &str) -> &str {
    let start = code.find("for &j in nbrs").expect("a neighbour loop");
    &code[start..]
}

#[test]
fn absent_effects_leave_no_code_in_the_variant() {
    let off = show_loop(SRC, "demo", 3, &[]).unwrap();
    let on = show_loop(SRC, "demo", 3, &["mhd"]).unwrap();
    assert!(
        !off.contains("eta"),
        "the mhd term's field is read with mhd off:\n{off}"
    );
    assert!(!off.contains("-0.0"), "a zeroed term remains with mhd off:\n{off}");
    assert!(pair_body(&on).contains("eta_b"), "the mhd term is missing with mhd on");
}

#[test]
fn kernel_values_are_evaluated_once_per_side_and_pair() {
    let code = show_loop(SRC, "demo", 3, &["mhd"]).unwrap();
    let body = pair_body(&code);
    assert_eq!(body.matches("K::w_dw(q_a").count(), 1, "{body}");
    assert_eq!(body.matches("K::w_dw(q_b").count(), 1, "{body}");
}

#[test]
fn a_only_factors_are_hoisted_out_of_the_neighbour_loop() {
    let code = show_loop(SRC, "demo", 3, &[]).unwrap();
    let (pre, body) = code.split_at(code.find("for &j in nbrs").unwrap());
    // P_a / rho_a^2 is computed before the loop, and not inside it
    assert!(pre.contains("ai.P"), "{pre}");
    assert!(!body.contains("ai.P"), "a-side load inside the pair loop:\n{body}");
    assert!(!body.contains("rho_a"), "a-side factor recomputed per pair:\n{body}");
}

#[test]
fn vector_algebra_is_unrolled_for_the_dimension() {
    let c2 = show_loop(SRC, "demo", 2, &[]).unwrap();
    let c3 = show_loop(SRC, "demo", 3, &[]).unwrap();
    assert!(
        c3.contains("dx2") && !c2.contains("dx2"),
        "2D must not touch a third position component"
    );
    assert!(!c3.contains("for k in"), "no runtime loop over components");
}

#[test]
fn common_subexpressions_of_fused_operators_are_shared() {
    let c = compile(SRC.parse().unwrap()).unwrap();
    let ir = &c.loops[0][2]; // 3D
                             // one kernel call per side in the DAG whatever the number of operators using it
    let calls = ir
        .dag
        .nodes
        .iter()
        .filter(|n| matches!(n, sphdsl::ir::Node::KCall(_)))
        .count();
    assert_eq!(calls, 2);
}

/// Lines `let tN = ...` of the pair loop that multiply, divide or negate.
fn pair_ops(code: &str) -> (usize, usize) {
    let body = pair_body(code);
    let lets: Vec<&str> = body.lines().map(str::trim).filter(|l| l.starts_with("let t")).collect();
    let muls = lets.iter().map(|l| l.matches(" * ").count()).sum();
    let negs = lets.iter().filter(|l| l.contains("= -") || l.contains("(-t")).count();
    (muls, negs)
}

const SCALARS: &str = r#"
fields { x: vecd, h: scalar, m: scalar, rho: scalar, eta: scalar, v: vec3 }
loop demo {
    op chain {
        out dv: vec3;
        sum dv -= m[b] * v[b] * eta[b] / rho[a];
    }
    op dens {
        out s: scalar;
        sum s -= m[b] * W(h[a]);
    }
}
"#;

#[test]
fn a_product_chain_multiplies_its_scalars_before_the_vector() {
    let code = show_loop(SCALARS, "demo", 3, &[]).unwrap();
    // (m_b eta_b) / rho_a is one scalar (two products, the division by the hoisted rho_a
    // being a product with its reciprocal), then three for the components, and m_b W_a:
    // 6 products in all, where a left-to-right expansion takes 3 + 3 + 3 + 1 = 10
    let (muls, _) = pair_ops(&code);
    assert_eq!(muls, 6, "{code}");
}

#[test]
fn negations_cost_no_instruction_in_the_pair_loop() {
    let code = show_loop(SCALARS, "demo", 3, &[]).unwrap();
    let (_, negs) = pair_ops(&code);
    assert_eq!(negs, 0, "a negation left in the pair loop:\n{code}");
    // a sum of negated terms adds them and is read negated after the loop
    let body = pair_body(&code);
    assert!(!body.contains("-= "), "{body}");
    assert!(body.contains("(-acc_s_0)") && body.contains("(-acc_dv_0)"), "{body}");
    // the force loop of SRC subtracts its pressure term: no negation there either
    let code = show_loop(SRC, "demo", 3, &["mhd"]).unwrap();
    assert_eq!(pair_ops(&code).1, 0, "{code}");
}

const GATED: &str = r#"
fields { x: vecd, h: scalar, m: scalar, eta: scalar }
loop demo {
    effect e;
    op one {
        out s: scalar;
        sum s += m[b] * W(h[a]);
    }
    op two if e {
        sum s -= eta[b] * W(h[a]);
    }
}
"#;

#[test]
fn a_subtracted_term_of_an_effect_leaves_no_add_when_the_effect_is_off() {
    // the generic code (const-generic effect switches) subtracts an effect's term as
    // `if on { a - x } else { a }`: a - (-0.0) would be a + 0.0, which the compiler must keep
    let code = sphdsl::pretty(sphdsl::expand(GATED.parse().unwrap()));
    let body = pair_body(&code);
    let folded = body
        .lines()
        .any(|l| l.contains("= if ") && l.contains(" - ") && l.contains("} else {"));
    assert!(folded, "the gated term is not subtracted inside its condition:\n{body}");
}

const SHARED_DENOMINATOR: &str = r#"
fields { x: vecd, h: scalar, m: scalar, rho: scalar, P: scalar, u: scalar }
loop demo {
    effect heat;
    /// a quotient by a per-pair value
    op pressure {
        out dvdt: vec3;
        sum dvdt -= m[b] * P[b] / rho[b]^2 * gradW(h[a]);
    }
    /// another quotient by the same value, only with `heat`
    op heating if heat {
        out dudt: scalar;
        sum dudt += m[b] * u[b] / rho[b]^2 * W(h[a]);
    }
}
"#;

#[test]
fn quotients_sharing_a_per_pair_denominator_share_one_division() {
    let divisions = |effects: &[&str]| {
        let code = show_loop(SHARED_DENOMINATOR, "demo", 3, effects).unwrap();
        let body = pair_body(&code).to_string();
        (body.matches(" / ").count(), body.contains("1f64 / "), body)
    };
    // 1/r, then one division by rho_b^2 whether one quotient uses it or two
    let (n_off, recip_off, off) = divisions(&[]);
    assert_eq!(n_off, 2, "{off}");
    assert!(!recip_off, "a reciprocal used once should stay a quotient:\n{off}");
    let (n_on, recip_on, on) = divisions(&["heat"]);
    assert_eq!(n_on, 2, "two quotients by rho_b^2 should share one division:\n{on}");
    assert!(recip_on, "the shared reciprocal is missing:\n{on}");
}

#[test]
fn the_generic_code_folds_a_reciprocal_only_in_the_variants_that_use_it_once() {
    // heat off: P_b / rho_b^2 alone (variant bit 0); heat on: the reciprocal is shared
    // (bit 1). The generic code must carry both forms and a table with exactly bit 0 set.
    let code = sphdsl::pretty(sphdsl::expand(SHARED_DENOMINATOR.parse().unwrap()));
    let eval = &code[code.find("pub fn eval_d3").expect("eval_d3")..];
    // the scalar form alone (a lane form, generated for a body this long, has its own table)
    let eval = &eval[..eval[1..].find("pub fn ").map_or(eval.len(), |e| e + 1)];
    let tables: Vec<&str> = eval.lines().filter(|l| l.contains("const FOLD_")).collect();
    assert_eq!(tables.len(), 1, "one product folds in some variants only:\n{eval}");
    assert!(
        tables[0].contains("= [1u64]"),
        "only the heat-off variant should fold: {}",
        tables[0]
    );
    // the variant's bit read once per particle, and the folded form chosen by it
    let flag = eval.lines().any(|l| l.contains("let fold_") && l.contains("FOLD_"));
    let chosen = eval.lines().any(|l| l.contains("if fold_") && l.contains(" / "));
    assert!(flag && chosen, "the folded form is not chosen by the table:\n{eval}");
}

#[test]
fn each_variant_is_costed_as_its_own_code() {
    let cost = |effects: &[&str]| -> usize {
        let code = show_loop(SHARED_DENOMINATOR, "demo", 3, effects).unwrap();
        let line = code
            .lines()
            .find(|l| l.contains("Its cost per pair:"))
            .expect("a cost line");
        let n = line.split("Its cost per pair: ").nth(1).unwrap();
        n.split(' ').next().unwrap().parse().unwrap()
    };
    let (off, on) = (cost(&[]), cost(&["heat"]));
    // heating adds W_a = C h^-3 w, m_b u_b, times 1/rho_b^2, times W_a and one accumulation;
    // the reciprocal it then shares is the pressure term's division either way, but that
    // term's (m_b P_b) / rho_b^2 becomes (m_b P_b) * (1/rho_b^2): one flop more
    assert_eq!(on - off, 5 + 1, "heat off {off} flops, on {on}");
}
