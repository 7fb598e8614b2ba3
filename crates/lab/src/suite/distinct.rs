//! Lists without repeats, as the suite's arguments and tables need them.

/// `xs` without repeats, in first-seen order.
pub fn in_order<T: PartialEq + Clone>(xs: &[T]) -> Vec<T> {
    let mut out: Vec<T> = Vec::new();
    for x in xs {
        if !out.contains(x) {
            out.push(x.clone());
        }
    }
    out
}
