//! Compile-error tests of `sph_ops!`: each program under `tests/ui/` has exactly one mistake,
//! and its `.stderr` file records the message and the tokens it points at.
#[test]
fn dsl_compile_errors() {
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/*.rs");
}
