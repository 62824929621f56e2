//! Argument parsers shared by the subcommands.

/// `A,B` → `[A, B]`, both finite numbers.
pub fn parse_pair(s: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [a, b] = parts.as_slice() else {
        return Err(format!("expected two numbers separated by a comma, got `{s}`"));
    };
    Ok([finite(a)?, finite(b)?])
}

fn finite(t: &str) -> Result<f64, String> {
    let v: f64 = t.parse().map_err(|_| format!("`{t}` is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("`{t}` is not finite"))
    }
}
