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

/// One piece of work of [`Circuit::expr_to_string`]'s walk.
enum Task {
    /// Write this expression.
    Expr(ExprId),
    /// Write this operand, in brackets when it binds less tightly than the given precedence.
    Operand(ExprId, u8),
    /// Write this text.
    Text(&'static str),
}

impl Circuit {
    /// The expression as source text, names dotted.
    ///
    /// Iterative (an explicit stack of what is still to write), so that a sum of 100,000 terms
    /// cannot overflow the machine stack.
    pub fn expr_to_string(&self, id: ExprId) -> String {
        let mut out = String::new();
        let mut tasks = vec![Task::Expr(id)];
        // Tasks are pushed in reverse: the last pushed is written first.
        while let Some(task) = tasks.pop() {
            match task {
                Task::Text(t) => out.push_str(t),
                Task::Operand(id, min_prec) => {
                    if prec(self.exprs.get(id)) < min_prec {
                        tasks.extend([Task::Text(")"), Task::Expr(id), Task::Text("(")]);
                    } else {
                        tasks.push(Task::Expr(id));
                    }
                }
                Task::Expr(id) => {
                    // Right operands of - and / need brackets at equal precedence: a - (b - c).
                    let bin = |a, b, op, p: u8| [Task::Operand(b, p + 1), Task::Text(op), Task::Operand(a, p)];
                    match self.exprs.get(id) {
                        Expr::Const(c) => out.push_str(&format_number(c)),
                        Expr::Param(p) => out.push_str(&self.params[p].name),
                        Expr::Neuron(n) => out.push_str(&self.neurons[n].name),
                        Expr::Neg(a) => tasks.extend([Task::Operand(a, 3), Task::Text("-")]),
                        Expr::Add(a, b) => tasks.extend(bin(a, b, " + ", 1)),
                        Expr::Sub(a, b) => tasks.extend(bin(a, b, " - ", 1)),
                        Expr::Mul(a, b) => tasks.extend(bin(a, b, " * ", 2)),
                        Expr::Div(a, b) => tasks.extend(bin(a, b, " / ", 2)),
                        Expr::Call(f, args) => {
                            tasks.push(Task::Text(")"));
                            for (i, a) in args.iter().take(f.arity()).enumerate().rev() {
                                tasks.push(Task::Expr(*a));
                                if i > 0 {
                                    tasks.push(Task::Text(", "));
                                }
                            }
                            tasks.extend([Task::Text("("), Task::Text(f.name())]);
                        }
                    }
                }
            }
        }
        out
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
