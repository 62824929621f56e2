//! Command-line numbers checked as they are parsed: the flags' counterpart of [`Check`].
//!
//! Each function here is a clap `value_parser` (`fn(&str) -> Result<T, String>`, or a closure
//! made by one), so a bad value is refused before the command runs, with clap's prefix naming
//! the flag and the value and ours saying what is allowed, in the words of a config file's
//! check:
//!
//! ```text
//! error: invalid value 'nan' for '--seconds <SECONDS>': nan is out of range (allowed: > 0 and <= 1000000 s)
//! ```
//!
//! A flag that overrides a config-file key is not checked here but by the file's own
//! [`Validate`](crate::Validate) after the override ([`check_overrides`](crate::check_overrides)),
//! so that it has exactly the file's range.
//!
//! [`Check`]: crate::Check

use std::fmt::Display;
use std::ops::RangeInclusive;
use std::str::FromStr;

/// The longest `--seconds` (and other durations in s) a command accepts: 10⁶ s, 11.6 days.
///
/// `Duration::from_secs_f64` panics above 2⁶⁴ s and `Instant + Duration` above what the
/// monotonic clock's signed 64-bit seconds hold (2⁶³ s less the uptime); 10⁶ s is far below
/// both, also with the margins callers add (`proprio loopback` waits `--seconds` + 30 s), and
/// far above any run anyone waits for.
pub const MAX_SECONDS: f64 = 1e6;

/// `text is out of range (allowed: ...)`: the message of every parser here.
fn out_of_range(text: &str, allowed: &str) -> String {
    format!("{text} is out of range (allowed: {allowed})")
}

fn number(text: &str, allowed: &str) -> Result<f64, String> {
    text.trim().parse().map_err(|_| format!("`{text}` is not a number (allowed: {allowed})"))
}

/// Any finite number (no `nan`, `inf`).
pub fn finite(text: &str) -> Result<f64, String> {
    const ALLOWED: &str = "a finite number";
    let v = number(text, ALLOWED)?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(out_of_range(text, ALLOWED))
    }
}

/// A duration in seconds: finite, `0 < s ≤` [`MAX_SECONDS`].
pub fn seconds(text: &str) -> Result<f64, String> {
    above(0.0, MAX_SECONDS, "s")(text)
}

/// A finite number `lo ≤ v ≤ hi` (allowed: `lo to hi`, as [`Check::within`](crate::Check::within)).
pub fn within(
    lo: f64,
    hi: f64,
) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync + 'static {
    move |text: &str| {
        let allowed = format!("{lo} to {hi}");
        let v = number(text, &allowed)?;
        if v.is_finite() && (lo..=hi).contains(&v) {
            Ok(v)
        } else {
            Err(out_of_range(text, &allowed))
        }
    }
}

/// A finite number `lo < v ≤ hi` in `unit` (allowed: `> lo and <= hi unit`).
pub fn above(
    lo: f64,
    hi: f64,
    unit: &'static str,
) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync + 'static {
    move |text: &str| {
        let allowed = format!("> {lo} and <= {hi} {unit}").trim_end().to_owned();
        let v = number(text, &allowed)?;
        if v.is_finite() && v > lo && v <= hi {
            Ok(v)
        } else {
            Err(out_of_range(text, &allowed))
        }
    }
}

/// A whole number in `range` (allowed: `lo to hi`); `-1`, `1.5`, `1e3` are refused with the
/// range, not only with clap's "invalid digit".
pub fn count<T>(
    range: RangeInclusive<T>,
) -> impl Fn(&str) -> Result<T, String> + Clone + Send + Sync + 'static
where
    T: FromStr + PartialOrd + Display + Copy + Send + Sync + 'static,
{
    let (lo, hi) = (*range.start(), *range.end());
    move |text: &str| {
        let allowed = format!("{lo} to {hi}");
        match text.trim().parse::<T>() {
            Ok(n) if lo <= n && n <= hi => Ok(n),
            Ok(_) => Err(out_of_range(text, &allowed)),
            // A negative or too large whole number is out of range, not malformed.
            Err(_) if is_integer(text.trim()) => Err(out_of_range(text, &allowed)),
            Err(_) => Err(format!("`{text}` is not a whole number (allowed: {allowed})")),
        }
    }
}

fn is_integer(t: &str) -> bool {
    let digits = t.strip_prefix(['-', '+']).unwrap_or(t);
    !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit())
}

/// `A,B` → `[A, B]`, each a finite number `lo ≤ v ≤ hi` (allowed: `lo to hi`).
pub fn pair(
    lo: f64,
    hi: f64,
) -> impl Fn(&str) -> Result<[f64; 2], String> + Clone + Send + Sync + 'static {
    move |text: &str| {
        let parts: Vec<&str> = text.split(',').map(str::trim).collect();
        let [a, b] = parts.as_slice() else {
            return Err(format!("expected two numbers separated by a comma, got `{text}`"));
        };
        let one = within(lo, hi);
        Ok([one(a)?, one(b)?])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seconds_are_finite_positive_and_bounded() {
        assert_eq!(seconds("2.5"), Ok(2.5));
        assert_eq!(seconds("1e6"), Ok(MAX_SECONDS));
        for bad in ["0", "-1", "nan", "NaN", "inf", "-inf", "1e19", "1e300", "1000000.1"] {
            let e = seconds(bad).unwrap_err();
            assert_eq!(e, format!("{bad} is out of range (allowed: > 0 and <= 1000000 s)"));
        }
        assert_eq!(
            seconds("ten").unwrap_err(),
            "`ten` is not a number (allowed: > 0 and <= 1000000 s)"
        );
    }

    #[test]
    fn every_accepted_duration_is_a_duration_an_instant_can_reach() {
        let d = std::time::Duration::from_secs_f64(seconds("1e6").unwrap() + 30.0);
        assert!(std::time::Instant::now().checked_add(d).is_some());
    }

    #[test]
    fn within_includes_both_ends() {
        let rate = within(0.0, 1.0);
        assert_eq!(rate("0"), Ok(0.0));
        assert_eq!(rate("1"), Ok(1.0));
        assert_eq!(rate("0.25"), Ok(0.25));
        for bad in ["-0.1", "1.5", "nan", "inf", "1e19"] {
            assert_eq!(rate(bad).unwrap_err(), format!("{bad} is out of range (allowed: 0 to 1)"));
        }
        assert!(rate("x").unwrap_err().contains("not a number (allowed: 0 to 1)"));
    }

    #[test]
    fn finite_refuses_only_nan_and_infinities() {
        assert_eq!(finite("-1e300"), Ok(-1e300));
        assert_eq!(finite("0"), Ok(0.0));
        for bad in ["nan", "inf", "-inf", "infinity"] {
            assert_eq!(
                finite(bad).unwrap_err(),
                format!("{bad} is out of range (allowed: a finite number)")
            );
        }
    }

    #[test]
    fn above_excludes_its_lower_end() {
        let gain = above(0.0, 10.0, "");
        assert_eq!(gain("10"), Ok(10.0));
        assert_eq!(gain("0").unwrap_err(), "0 is out of range (allowed: > 0 and <= 10)");
    }

    #[test]
    fn count_names_the_range_for_every_bad_whole_number() {
        let n = count(1u32..=1000);
        assert_eq!(n("1"), Ok(1));
        assert_eq!(n("1000"), Ok(1000));
        for bad in ["0", "1001", "-1", "99999999999999999999"] {
            assert_eq!(n(bad).unwrap_err(), format!("{bad} is out of range (allowed: 1 to 1000)"));
        }
        for bad in ["1.5", "1e3", "nan", ""] {
            assert_eq!(
                n(bad).unwrap_err(),
                format!("`{bad}` is not a whole number (allowed: 1 to 1000)")
            );
        }
    }

    #[test]
    fn pair_checks_both_numbers() {
        let toe = pair(-0.3, 0.3);
        assert_eq!(toe("0, -0.2"), Ok([0.0, -0.2]));
        assert_eq!(toe("0,nan").unwrap_err(), "nan is out of range (allowed: -0.3 to 0.3)");
        assert_eq!(toe("1,0").unwrap_err(), "1 is out of range (allowed: -0.3 to 0.3)");
        assert!(toe("0").unwrap_err().starts_with("expected two numbers"));
    }
}
