//! Printing IR expressions back in source syntax, with only the parentheses they need.

use super::{Circuit, Expr, ExprId};

fn prec(e: Expr) -> u8 {
    match e {
        Expr::Add(..) | Expr::Sub(..) => 1,
        Expr::Mul(..) | Expr::Div(..) => 2,
        Expr::Neg(_) => 3,
        _ => 4,
    }
}

impl Circuit {
    /// The expression as source text, names dotted.
    pub fn expr_to_string(&self, id: ExprId) -> String {
        let mut s = String::new();
        self.write_expr(id, &mut s);
        s
    }

    fn write_operand(&self, id: ExprId, min_prec: u8, out: &mut String) {
        if prec(self.exprs.get(id)) < min_prec {
            out.push('(');
            self.write_expr(id, out);
            out.push(')');
        } else {
            self.write_expr(id, out);
        }
    }

    fn write_expr(&self, id: ExprId, out: &mut String) {
        let bin = |a, b, op: &str, p: u8, out: &mut String| {
            self.write_operand(a, p, out);
            out.push_str(op);
            // Right operands of - and / need brackets at equal precedence: a - (b - c).
            self.write_operand(b, p + 1, out);
        };
        match self.exprs.get(id) {
            Expr::Const(c) => out.push_str(&format_number(c)),
            Expr::Param(p) => out.push_str(&self.params[p].name),
            Expr::Neuron(n) => out.push_str(&self.neurons[n].name),
            Expr::Neg(a) => {
                out.push('-');
                self.write_operand(a, 3, out);
            }
            Expr::Add(a, b) => bin(a, b, " + ", 1, out),
            Expr::Sub(a, b) => bin(a, b, " - ", 1, out),
            Expr::Mul(a, b) => bin(a, b, " * ", 2, out),
            Expr::Div(a, b) => bin(a, b, " / ", 2, out),
            Expr::Call(f, args) => {
                out.push_str(f.name());
                out.push('(');
                for (i, a) in args.iter().take(f.arity()).enumerate() {
                    if i > 0 {
                        out.push_str(", ");
                    }
                    self.write_expr(*a, out);
                }
                out.push(')');
            }
        }
    }
}

/// A number in the shortest form that reads back exactly (`0.1`, `1e-300`, `10.0`).
pub fn format_number(v: f64) -> String {
    if v.is_finite() {
        ryu::Buffer::new().format_finite(v).to_string()
    } else if v.is_nan() {
        "NaN".into()
    } else if v > 0.0 {
        "inf".into()
    } else {
        "-inf".into()
    }
}
