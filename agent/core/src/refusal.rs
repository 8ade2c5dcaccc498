//! How a refusal quotes what it refuses: every message that goes back to whoever sent bad input
//! (a request's reply, a file's error) names the field and quotes at most a short excerpt, so
//! a hostile input is never echoed whole (a 1e308 pose is not 309 digits, a megabyte id is not
//! a megabyte of reply).

/// The longest excerpt of a text a refusal quotes, in characters.
pub const MAX_EXCERPT: usize = 40;
/// The longest run of digits a refusal shows.
pub const MAX_DIGITS: usize = 16;
/// The longest refusal, in characters.
pub const MAX_MESSAGE: usize = 400;

/// A number as a refusal shows it: two decimals while that is short, else scientific notation.
pub fn number(x: f64) -> String {
    if x.is_finite() && x.abs() < 1e6 {
        format!("{x:.2}")
    } else {
        format!("{x:.3e}")
    }
}

/// At most [`MAX_EXCERPT`] characters of `text`, quoted (`"…"` marks a cut), its runs of
/// digits cut as [`shorten`] cuts them.
pub fn quote(text: &str) -> String {
    let mut cut: String = text.chars().take(MAX_EXCERPT).collect();
    if text.chars().nth(MAX_EXCERPT).is_some() {
        cut.push('…');
    }
    shorten(&format!("{cut:?}"))
}

/// `message` with every quoted part (between `"`, `` ` `` or `'`) longer than
/// [`MAX_EXCERPT`] cut, every run of digits longer than [`MAX_DIGITS`] cut and counted, and
/// the whole at most [`MAX_MESSAGE`] characters.
pub fn shorten(message: &str) -> String {
    let chars: Vec<char> = message.chars().collect();
    let mut out = String::with_capacity(message.len().min(MAX_MESSAGE + 8));
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_ascii_digit() {
            let end = chars[i..]
                .iter()
                .position(|d| !d.is_ascii_digit())
                .map_or(chars.len(), |n| i + n);
            let run = end - i;
            if run > MAX_DIGITS {
                out.extend(&chars[i..i + 6]);
                out.push_str(&format!("…({run} digits)"));
            } else {
                out.extend(&chars[i..end]);
            }
            i = end;
        } else if matches!(c, '"' | '`' | '\'') {
            // a quoted part, up to the same quote (or the end)
            let close = chars[i + 1..]
                .iter()
                .position(|&d| d == c)
                .map(|n| i + 1 + n);
            let end = close.unwrap_or(chars.len());
            let inner = &chars[i + 1..end];
            out.push(c);
            if inner.len() > MAX_EXCERPT {
                out.push_str(&shorten_plain(&inner[..MAX_EXCERPT]));
                out.push('…');
            } else {
                out.push_str(&shorten_plain(inner));
            }
            if close.is_some() {
                out.push(c);
            }
            i = end + 1;
        } else {
            out.push(c);
            i += 1;
        }
        if out.chars().count() > MAX_MESSAGE {
            let mut cut: String = out.chars().take(MAX_MESSAGE).collect();
            cut.push('…');
            return cut;
        }
    }
    out
}

/// A quoted part, shortened in turn (a quote inside it is dropped: no nesting).
fn shorten_plain(chars: &[char]) -> String {
    let text: String = chars
        .iter()
        .filter(|c| !matches!(c, '"' | '`' | '\''))
        .collect();
    shorten(&text)
}

/// Whether `message` obeys the limits [`shorten`] enforces (for the fuzz tests).
pub fn is_short(message: &str) -> bool {
    let mut digits = 0;
    for c in message.chars() {
        digits = if c.is_ascii_digit() { digits + 1 } else { 0 };
        if digits > MAX_DIGITS {
            return false;
        }
    }
    message.chars().count() <= MAX_MESSAGE + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quoted_id_of_many_digits_is_cut() {
        // found by the goals-file fuzz target: a chair id of 17 digits came back whole
        let q = quote("chair-11111111111111111");
        assert!(is_short(&q), "{q}");
        assert!(q.starts_with("\"chair-111111…(17 digits)"), "{q}");
    }

    #[test]
    fn huge_numbers_and_long_quotes_are_cut() {
        let big = format!("{:.2}", 1e308);
        assert!(big.len() > 300);
        let m = shorten(&format!("goal at ({big}, 0.00) is outside the map"));
        assert!(
            m.len() < 80 && m.contains("309 digits") && m.contains("outside"),
            "{m}"
        );
        assert!(is_short(&m));
        assert!(!is_short(&big));
        assert_eq!(number(1e308), "1.000e308");
        assert_eq!(number(-1.23456), "-1.23");
        let id = "x".repeat(100_000);
        let m = shorten(&format!("unknown variant `{id}`, expected `add`"));
        assert!(m.len() < 120 && m.ends_with("expected `add`"), "{m}");
        assert_eq!(quote(&id).chars().count(), MAX_EXCERPT + 3);
        assert_eq!(quote("abc"), "\"abc\"");
        let long = "word ".repeat(1000);
        assert!(shorten(&long).chars().count() <= MAX_MESSAGE + 1);
        // a quote inside a quoted part does not shield its digits (found by fuzzing)
        let m = shorten("`version922337203685477580'`: unknown field");
        assert!(is_short(&m), "{m}");
        // short messages pass unchanged
        let plain = "`pose[1]`: invalid type: string \"a\", expected f64";
        assert_eq!(shorten(plain), plain);
    }
}
