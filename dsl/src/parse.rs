//! Parsing: tokens -> [`crate::ast`]. Errors point at the token that failed.
use crate::ast::*;
use syn::parse::{Parse, ParseStream};
use syn::{braced, bracketed, parenthesized, Attribute, Ident, LitFloat, LitInt, Result, Token};

fn docs(attrs: &[Attribute]) -> Result<Vec<String>> {
    let mut out = Vec::new();
    for a in attrs {
        if !a.path().is_ident("doc") {
            return Err(syn::Error::new_spanned(
                a,
                "only doc comments (`/// formula`) may be attached here",
            ));
        }
        if let syn::Meta::NameValue(nv) = &a.meta {
            if let syn::Expr::Lit(syn::ExprLit {
                lit: syn::Lit::Str(s), ..
            }) = &nv.value
            {
                out.push(s.value().trim().to_string());
            }
        }
    }
    Ok(out)
}

fn parse_ty(input: ParseStream) -> Result<(Ty, proc_macro2::Span)> {
    let id: Ident = input.parse()?;
    let ty = match id.to_string().as_str() {
        "scalar" => Ty::Scalar,
        "vecd" => Ty::VecD,
        "vec3" => Ty::Vec3,
        "tensor" => Ty::Tensor,
        other => {
            return Err(syn::Error::new(
                id.span(),
                format!(
                    "unknown type `{other}`: expected `scalar`, `vecd` (d components, as positions), \
                     `vec3` (three components, as v and B) or `tensor`"
                ),
            ))
        }
    };
    Ok((ty, id.span()))
}

fn keyword(input: ParseStream, kw: &str) -> bool {
    input.peek(Ident) && input.fork().parse::<Ident>().map(|i| i == kw).unwrap_or(false)
}

fn expect_keyword(input: ParseStream, kw: &str, what: &str) -> Result<Ident> {
    let id: Ident = input
        .parse()
        .map_err(|e| syn::Error::new(e.span(), format!("expected `{kw}` {what}")))?;
    if id != kw {
        return Err(syn::Error::new(
            id.span(),
            format!("expected `{kw}` {what}, found `{id}`"),
        ));
    }
    Ok(id)
}

impl Parse for Module {
    fn parse(input: ParseStream) -> Result<Self> {
        let mut krate = None;
        if input.peek(Token![crate]) && input.peek2(Token![=]) {
            input.parse::<Token![crate]>()?;
            input.parse::<Token![=]>()?;
            krate = Some(input.parse::<syn::Path>()?);
            input.parse::<Token![;]>()?;
        }
        let mut fields = Vec::new();
        let mut params = Vec::new();
        let mut loops = Vec::new();
        while !input.is_empty() {
            let attrs = input.call(Attribute::parse_outer)?;
            if keyword(input, "fields") {
                input.parse::<Ident>()?;
                let body;
                braced!(body in input);
                while !body.is_empty() {
                    let name: Ident = body.parse()?;
                    body.parse::<Token![:]>()?;
                    let (ty, ty_span) = parse_ty(&body)?;
                    fields.push(FieldDecl { name, ty, ty_span });
                    if !body.is_empty() {
                        body.parse::<Token![,]>()?;
                    }
                }
            } else if keyword(input, "params") {
                input.parse::<Ident>()?;
                let body;
                braced!(body in input);
                let list = body.parse_terminated(Ident::parse, Token![,])?;
                params.extend(list);
            } else if input.peek(Token![loop]) || keyword(input, "local") {
                loops.push(parse_loop(input, docs(&attrs)?)?);
            } else {
                return Err(
                    input.error("expected `fields { .. }`, `params { .. }`, `loop NAME { .. }` or `local NAME { .. }`")
                );
            }
        }
        Ok(Module {
            krate,
            fields,
            params,
            loops,
        })
    }
}

fn parse_loop(input: ParseStream, doc: Vec<String>) -> Result<Loop> {
    let kind = if input.peek(Token![loop]) {
        input.parse::<Token![loop]>()?;
        LoopKind::Gather
    } else {
        input.parse::<Ident>()?;
        LoopKind::Local
    };
    let name: Ident = input.parse()?;
    let mut dims = vec![1, 2, 3];
    let mut dims_span = name.span();
    if input.peek(syn::token::Paren) {
        let args;
        parenthesized!(args in input);
        let kw = expect_keyword(&args, "dims", "in the loop's options, as `(dims = [2, 3])`")?;
        dims_span = kw.span();
        args.parse::<Token![=]>()?;
        let list;
        bracketed!(list in args);
        let lits = list.parse_terminated(LitInt::parse, Token![,])?;
        dims.clear();
        for l in lits {
            let d: usize = l.base10_parse()?;
            if !(1..=3).contains(&d) {
                return Err(syn::Error::new(l.span(), "a dimension must be 1, 2 or 3"));
            }
            if dims.contains(&d) {
                return Err(syn::Error::new(l.span(), format!("dimension {d} is listed twice")));
            }
            dims.push(d);
        }
        if dims.is_empty() {
            return Err(syn::Error::new(dims_span, "a loop needs at least one dimension"));
        }
    }
    let body;
    braced!(body in input);
    let mut effects = Vec::new();
    let mut ops = Vec::new();
    let mut conjugates = Vec::new();
    let mut shared = Vec::new();
    while !body.is_empty() {
        let attrs = body.call(Attribute::parse_outer)?;
        let doc = docs(&attrs)?;
        if keyword(&body, "effect") {
            body.parse::<Ident>()?;
            let name: Ident = body.parse()?;
            let mut values = Vec::new();
            if body.peek(Token![:]) {
                body.parse::<Token![:]>()?;
                values.push(body.parse::<Ident>()?);
                while body.peek(Token![|]) {
                    body.parse::<Token![|]>()?;
                    values.push(body.parse::<Ident>()?);
                }
            }
            let mut requires = Vec::new();
            let mut conflicts = Vec::new();
            loop {
                if keyword(&body, "requires") {
                    body.parse::<Ident>()?;
                    requires.push(body.parse()?);
                    while body.peek(Token![,]) {
                        body.parse::<Token![,]>()?;
                        requires.push(body.parse()?);
                    }
                } else if keyword(&body, "conflicts") {
                    body.parse::<Ident>()?;
                    conflicts.push(body.parse()?);
                    while body.peek(Token![,]) {
                        body.parse::<Token![,]>()?;
                        conflicts.push(body.parse()?);
                    }
                } else {
                    break;
                }
            }
            body.parse::<Token![;]>()?;
            effects.push(EffectDecl {
                doc,
                name,
                values,
                requires,
                conflicts,
            });
        } else if keyword(&body, "op") {
            body.parse::<Ident>()?;
            ops.push(parse_op(&body, doc)?);
        } else if body.peek(Token![let]) {
            shared.push(parse_stmt(&body)?);
        } else if keyword(&body, "conjugate") {
            body.parse::<Ident>()?;
            let args;
            parenthesized!(args in body);
            let a: Ident = args.parse()?;
            args.parse::<Token![,]>()?;
            let b: Ident = args.parse()?;
            body.parse::<Token![;]>()?;
            conjugates.push((a, b));
        } else {
            return Err(body.error(
                "expected `effect NAME;`, `effect NAME: VALUE | VALUE;`, `let NAME = ..;`, `op NAME { .. }` or `conjugate(OP, OP);`",
            ));
        }
    }
    // a loop-level `let` is a helper of every operator in the loop
    for op in &mut ops {
        op.stmts.splice(0..0, shared.iter().cloned());
    }
    Ok(Loop {
        doc,
        name,
        kind,
        dims,
        dims_span,
        effects,
        ops,
        conjugates,
    })
}

fn parse_cond(input: ParseStream) -> Result<Cond> {
    let mut lhs = parse_cond_atom(input)?;
    loop {
        if input.peek(Token![&&]) {
            input.parse::<Token![&&]>()?;
            lhs = Cond::And(Box::new(lhs), Box::new(parse_cond_atom(input)?));
        } else if input.peek(Token![||]) {
            input.parse::<Token![||]>()?;
            lhs = Cond::Or(Box::new(lhs), Box::new(parse_cond_atom(input)?));
        } else {
            return Ok(lhs);
        }
    }
}

fn parse_cond_atom(input: ParseStream) -> Result<Cond> {
    if input.peek(Token![!]) {
        input.parse::<Token![!]>()?;
        return Ok(Cond::Not(Box::new(parse_cond_atom(input)?)));
    }
    if input.peek(syn::token::Paren) {
        let inner;
        parenthesized!(inner in input);
        return parse_cond(&inner);
    }
    let id: Ident = input
        .parse()
        .map_err(|e| syn::Error::new(e.span(), "expected an effect name after `if`"))?;
    // `effect == value` or `effect != value` for an effect with values
    if input.peek(Token![==]) || input.peek(Token![!=]) {
        let negated = input.peek(Token![!=]);
        if negated {
            input.parse::<Token![!=]>()?;
        } else {
            input.parse::<Token![==]>()?;
        }
        let value: Ident = input
            .parse()
            .map_err(|e| syn::Error::new(e.span(), format!("expected one of the values of `{id}`")))?;
        let is = Cond::Is(id, value);
        return Ok(if negated { Cond::Not(Box::new(is)) } else { is });
    }
    Ok(Cond::Effect(id))
}

fn parse_op(input: ParseStream, doc: Vec<String>) -> Result<Op> {
    let name: Ident = input.parse()?;
    let cond = if input.peek(Token![if]) {
        input.parse::<Token![if]>()?;
        parse_cond(input)?
    } else {
        Cond::Always
    };
    let body;
    braced!(body in input);
    let mut stmts = Vec::new();
    while !body.is_empty() {
        stmts.push(parse_stmt(&body)?);
    }
    Ok(Op { doc, name, cond, stmts })
}

fn parse_stmt(input: ParseStream) -> Result<Stmt> {
    if input.peek(Token![let]) {
        input.parse::<Token![let]>()?;
        let name: Ident = input.parse()?;
        let side_param = if input.peek(syn::token::Paren) {
            let p;
            parenthesized!(p in input);
            Some(p.parse::<Ident>()?)
        } else {
            None
        };
        input.parse::<Token![=]>()?;
        let value = parse_expr(input)?;
        input.parse::<Token![;]>()?;
        return Ok(Stmt::Let {
            name,
            side_param,
            value,
        });
    }
    let kw: Ident = input
        .parse()
        .map_err(|e| syn::Error::new(e.span(), "expected a statement: `out`, `let`, `sum`, `max` or `post`"))?;
    let stmt = match kw.to_string().as_str() {
        "out" => {
            let name: Ident = input.parse()?;
            input.parse::<Token![:]>()?;
            let (ty, _) = parse_ty(input)?;
            Stmt::Out { name, ty }
        }
        "sum" => {
            let out: Ident = input.parse()?;
            let negate = if input.peek(Token![+=]) {
                input.parse::<Token![+=]>()?;
                false
            } else if input.peek(Token![-=]) {
                input.parse::<Token![-=]>()?;
                true
            } else {
                return Err(input.error("a sum accumulates: write `sum OUT += expr;` or `sum OUT -= expr;`"));
            };
            Stmt::Sum {
                out,
                negate,
                max: false,
                value: parse_expr(input)?,
            }
        }
        "max" => {
            let out: Ident = input.parse()?;
            input
                .parse::<Token![=]>()
                .map_err(|e| syn::Error::new(e.span(), "a maximum over neighbours is written `max OUT = expr;`"))?;
            Stmt::Sum {
                out,
                negate: false,
                max: true,
                value: parse_expr(input)?,
            }
        }
        "post" => {
            let out: Ident = input.parse()?;
            let kind = if input.peek(Token![+=]) {
                input.parse::<Token![+=]>()?;
                PostKind::Add
            } else if input.peek(Token![-=]) {
                input.parse::<Token![-=]>()?;
                PostKind::Sub
            } else if input.peek(Token![=]) {
                input.parse::<Token![=]>()?;
                PostKind::Assign
            } else {
                return Err(input.error("expected `=`, `+=` or `-=` after `post OUT`"));
            };
            Stmt::Post {
                out,
                kind,
                value: parse_expr(input)?,
            }
        }
        other => {
            return Err(syn::Error::new(
                kw.span(),
                format!("unknown statement `{other}`: expected `out`, `let`, `sum`, `max` or `post`"),
            ))
        }
    };
    input.parse::<Token![;]>()?;
    Ok(stmt)
}

/// Pratt parser; precedence low -> high: `||`, `&&`, comparisons, `+ -`, `* /`, unary, `^`, postfix.
pub fn parse_expr(input: ParseStream) -> Result<Expr> {
    parse_bin(input, 0)
}

fn peek_binop(input: ParseStream) -> Option<(BinOp, u8)> {
    // compound assignment tokens are not operators here
    if input.peek(Token![+=]) || input.peek(Token![-=]) || input.peek(Token![*=]) || input.peek(Token![/=]) {
        return None;
    }
    if input.peek(Token![||]) {
        Some((BinOp::Or, 1))
    } else if input.peek(Token![&&]) {
        Some((BinOp::And, 2))
    } else if input.peek(Token![<=]) {
        Some((BinOp::Le, 3))
    } else if input.peek(Token![>=]) {
        Some((BinOp::Ge, 3))
    } else if input.peek(Token![<]) {
        Some((BinOp::Lt, 3))
    } else if input.peek(Token![>]) {
        Some((BinOp::Gt, 3))
    } else if input.peek(Token![+]) {
        Some((BinOp::Add, 4))
    } else if input.peek(Token![-]) {
        Some((BinOp::Sub, 4))
    } else if input.peek(Token![*]) {
        Some((BinOp::Mul, 5))
    } else if input.peek(Token![/]) {
        Some((BinOp::Div, 5))
    } else {
        None
    }
}

fn eat_binop(input: ParseStream, op: BinOp) -> Result<proc_macro2::Span> {
    Ok(match op {
        BinOp::Or => input.parse::<Token![||]>()?.spans[0],
        BinOp::And => input.parse::<Token![&&]>()?.spans[0],
        BinOp::Le => input.parse::<Token![<=]>()?.spans[0],
        BinOp::Ge => input.parse::<Token![>=]>()?.spans[0],
        BinOp::Lt => input.parse::<Token![<]>()?.span,
        BinOp::Gt => input.parse::<Token![>]>()?.span,
        BinOp::Add => input.parse::<Token![+]>()?.span,
        BinOp::Sub => input.parse::<Token![-]>()?.span,
        BinOp::Mul => input.parse::<Token![*]>()?.span,
        BinOp::Div => input.parse::<Token![/]>()?.span,
    })
}

fn parse_bin(input: ParseStream, min_prec: u8) -> Result<Expr> {
    let mut lhs = parse_unary(input)?;
    while let Some((op, prec)) = peek_binop(input) {
        if prec < min_prec {
            break;
        }
        let span = eat_binop(input, op)?;
        let rhs = parse_bin(input, prec + 1)?;
        lhs = Expr::Bin {
            op,
            lhs: Box::new(lhs),
            rhs: Box::new(rhs),
            span,
        };
    }
    Ok(lhs)
}

fn parse_unary(input: ParseStream) -> Result<Expr> {
    if input.peek(Token![-]) {
        let t = input.parse::<Token![-]>()?;
        let value = parse_unary(input)?;
        return Ok(Expr::Neg {
            value: Box::new(value),
            span: t.span,
        });
    }
    if input.peek(Token![!]) {
        let t = input.parse::<Token![!]>()?;
        let value = parse_unary(input)?;
        return Ok(Expr::Not {
            value: Box::new(value),
            span: t.span,
        });
    }
    let base = parse_postfix(input)?;
    if input.peek(Token![^]) {
        let t = input.parse::<Token![^]>()?;
        let neg = if input.peek(Token![-]) {
            input.parse::<Token![-]>()?;
            true
        } else {
            false
        };
        let lit: LitInt = input.parse().map_err(|e| {
            syn::Error::new(
                e.span(),
                "an exponent after `^` must be an integer literal, as in `rho[a]^2`",
            )
        })?;
        let n: i32 = lit.base10_parse()?;
        return Ok(Expr::Pow {
            base: Box::new(base),
            exp: if neg { -n } else { n },
            span: t.span,
        });
    }
    Ok(base)
}

fn parse_postfix(input: ParseStream) -> Result<Expr> {
    let mut e = parse_primary(input)?;
    while input.peek(Token![.]) {
        input.parse::<Token![.]>()?;
        let comp: Ident = input.parse()?;
        e = Expr::Comp {
            base: Box::new(e),
            comp,
        };
    }
    Ok(e)
}

fn parse_primary(input: ParseStream) -> Result<Expr> {
    if input.peek(syn::token::Paren) {
        let inner;
        parenthesized!(inner in input);
        let e = parse_expr(&inner)?;
        if !inner.is_empty() {
            return Err(inner.error("unexpected tokens inside parentheses"));
        }
        return Ok(e);
    }
    if input.peek(LitFloat) {
        let l: LitFloat = input.parse()?;
        return Ok(Expr::Num {
            value: l.base10_parse()?,
            span: l.span(),
        });
    }
    if input.peek(LitInt) {
        let l: LitInt = input.parse()?;
        return Ok(Expr::Num {
            value: l.base10_parse::<i64>()? as f64,
            span: l.span(),
        });
    }
    if input.peek(Token![if]) {
        let t = input.parse::<Token![if]>()?;
        let cond = parse_bin_nobrace(input)?;
        let then;
        braced!(then in input);
        let then = parse_expr(&then)?;
        input
            .parse::<Token![else]>()
            .map_err(|e| syn::Error::new(e.span(), "an `if` expression needs an `else { .. }` branch"))?;
        let other;
        braced!(other in input);
        let other = parse_expr(&other)?;
        return Ok(Expr::If {
            cond: Box::new(cond),
            then: Box::new(then),
            other: Box::new(other),
            span: t.span,
        });
    }
    let id: Ident = input
        .parse()
        .map_err(|e| syn::Error::new(e.span(), "expected an expression"))?;
    if input.peek(syn::token::Bracket) {
        let inner;
        bracketed!(inner in input);
        let side: Ident = inner
            .parse()
            .map_err(|e| syn::Error::new(e.span(), "a field is indexed by its side: `name[a]` or `name[b]`"))?;
        if !inner.is_empty() {
            return Err(inner.error("a field is indexed by its side only: `name[a]` or `name[b]`"));
        }
        return Ok(Expr::Index { field: id, side });
    }
    if input.peek(syn::token::Paren) {
        let inner;
        parenthesized!(inner in input);
        let mut args = Vec::new();
        while !inner.is_empty() {
            args.push(parse_expr(&inner)?);
            if !inner.is_empty() {
                inner.parse::<Token![,]>()?;
            }
        }
        let span = id.span();
        return Ok(Expr::Call { func: id, args, span });
    }
    Ok(Expr::Ident(id))
}

/// The condition of an `if` expression: a full expression that stops before `{`.
fn parse_bin_nobrace(input: ParseStream) -> Result<Expr> {
    parse_expr(input)
}

/// Parse a whole DSL module from tokens.
pub fn parse_module(tokens: proc_macro2::TokenStream) -> Result<Module> {
    syn::parse2::<Module>(tokens)
}
