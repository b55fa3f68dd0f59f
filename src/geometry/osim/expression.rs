//! The force expressions of `ExpressionBasedPointToPointForce` elements: what talus writes for
//! a ligament law or a Hertz pair (Eqs. 11–13) and reads back, in OpenSim's units.

/// A force magnitude as an `ExpressionBasedPointToPointForce` expression in the distance `d`
/// \[m\] between its two points: what talus writes for a law or a Hertz pair, and reads back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ForceExpression {
    /// Funk's law F = A (exp(Bε) − 1), ε = (d − L)/L > 0 (exp(x) − 1 written as
    /// 2 exp(x/2) sinh(x/2), which keeps its digits near slack as `expm1` does).
    Funk {
        /// A \[N\].
        a: f64,
        /// B [–].
        b: f64,
        /// Slack length L \[m\].
        slack_m: f64,
    },
    /// Eq. (6) as printed: F = A exp(Bε − 1) for ε > 0, else 0.
    Literal {
        /// A \[N\].
        a: f64,
        /// B [–].
        b: f64,
        /// Slack length L \[m\].
        slack_m: f64,
    },
    /// A Hertz pair between the sphere centres (Eqs. 11–13):
    /// F = 2E/(3(1 − ν²)) sqrt(r_a r_b/(r_a − r_b)) max(d + r_b − r_a, 0)^1.5, a tension.
    Hertz {
        /// Young's modulus \[Pa\].
        e_pa: f64,
        /// Poisson's ratio.
        nu: f64,
        /// Female radius r_a \[m\].
        r_a_m: f64,
        /// Male radius r_b \[m\].
        r_b_m: f64,
    },
}

/// Expression templates: `{k}` is the k-th number. OpenSim's parser (Lepton) takes no spaces.
const FUNK: &str = "{0}*2*exp({1}*max(d-{2},0)/{2}/2)*sinh({1}*max(d-{2},0)/{2}/2)";
/// Funk's law as one would write it by hand (read, never written).
const FUNK_PLAIN: &str = "{0}*(exp({1}*max(d-{2},0)/{2})-1)";
const LITERAL: &str = "{0}*exp({1}*(d-{2})/{2}-1)*(1-step({2}-d))";
const HERTZ: &str = "2*{0}/(3*(1-{1}^2))*sqrt({2}*{3}/({2}-{3}))*max(d+{3}-{2},0)^1.5";

impl ForceExpression {
    /// The expression text, numbers in shortest round-trip form.
    pub fn text(&self) -> String {
        match *self {
            ForceExpression::Funk { a, b, slack_m } => fill(FUNK, &[a, b, slack_m]),
            ForceExpression::Literal { a, b, slack_m } => fill(LITERAL, &[a, b, slack_m]),
            ForceExpression::Hertz { e_pa, nu, r_a_m, r_b_m } => fill(HERTZ, &[e_pa, nu, r_a_m, r_b_m]),
        }
    }

    /// Reads an expression of one of talus's forms (whitespace ignored); None for any other.
    pub fn parse(text: &str) -> Option<ForceExpression> {
        let text: String = text.chars().filter(|c| !c.is_whitespace()).collect();
        if let Some(v) = matches(FUNK, &text).or_else(|| matches(FUNK_PLAIN, &text)) {
            return Some(ForceExpression::Funk { a: v[0], b: v[1], slack_m: v[2] });
        }
        if let Some(v) = matches(LITERAL, &text) {
            return Some(ForceExpression::Literal { a: v[0], b: v[1], slack_m: v[2] });
        }
        matches(HERTZ, &text).map(|v| ForceExpression::Hertz { e_pa: v[0], nu: v[1], r_a_m: v[2], r_b_m: v[3] })
    }
}

/// A template with its holes filled.
fn fill(template: &str, values: &[f64]) -> String {
    let mut out = template.to_string();
    for (k, v) in values.iter().enumerate() {
        out = out.replace(&format!("{{{k}}}"), &v.to_string());
    }
    out
}

/// The numbers of `text` if it is `template` with numbers in its holes (a hole used twice
/// must hold the same number both times).
fn matches(template: &str, text: &str) -> Option<Vec<f64>> {
    let holes = template.matches('{').count();
    let mut values: Vec<Option<f64>> = Vec::new();
    let (mut t, mut s) = (template, text);
    while !t.is_empty() {
        if let Some(rest) = t.strip_prefix('{') {
            let close = rest.find('}')?;
            let k: usize = rest[..close].parse().ok()?;
            t = &rest[close + 1..];
            let len = number_length(s);
            let v: f64 = s[..len].parse().ok()?;
            s = &s[len..];
            if values.len() <= k {
                values.resize(k + 1, None);
            }
            match values[k] {
                Some(w) if w != v => return None,
                _ => values[k] = Some(v),
            }
        } else {
            let c = t.chars().next()?;
            s = s.strip_prefix(c)?;
            t = &t[c.len_utf8()..];
        }
    }
    (s.is_empty() && holes > 0).then_some(())?;
    values.into_iter().collect()
}

/// Length of the number at the start of `s` (digits, '.', an exponent with its sign).
fn number_length(s: &str) -> usize {
    let b = s.as_bytes();
    let mut i = usize::from(b.first() == Some(&b'-'));
    while i < b.len() {
        let c = b[i];
        let exponent_sign = (c == b'-' || c == b'+') && i > 0 && matches!(b[i - 1], b'e' | b'E');
        if !(c.is_ascii_digit() || c == b'.' || c == b'e' || c == b'E' || exponent_sign) {
            break;
        }
        i += 1;
    }
    i
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expressions_read_back_what_they_write() {
        let cases = [
            ForceExpression::Funk { a: 0.2868, b: 34.62, slack_m: 0.012345678901234567 },
            ForceExpression::Literal { a: 1.5e-3, b: 7.0, slack_m: 0.03 },
            ForceExpression::Hertz { e_pa: 1e7, nu: 0.46, r_a_m: 0.02305, r_b_m: 0.01894 },
        ];
        for c in cases {
            let text = c.text();
            assert!(!text.contains(' '), "{text}");
            assert_eq!(ForceExpression::parse(&text), Some(c), "{text}");
        }
    }

    #[test]
    fn funk_by_hand_is_read_and_other_expressions_are_not() {
        assert_eq!(
            ForceExpression::parse("0.2 * (exp(30*max(d-0.02,0)/0.02)-1)"),
            Some(ForceExpression::Funk { a: 0.2, b: 30.0, slack_m: 0.02 })
        );
        // A slack length that differs between its two holes, a different law, a trailing term.
        assert_eq!(ForceExpression::parse("0.2*(exp(30*max(d-0.02,0)/0.03)-1)"), None);
        assert_eq!(ForceExpression::parse("100*(d-0.02)"), None);
        assert_eq!(ForceExpression::parse("0.2*(exp(30*max(d-0.02,0)/0.02)-1)+1"), None);
    }

    #[test]
    fn funk_expression_is_funks_law_in_metres() {
        // Evaluate the written form by hand at d = 1.1 L: 2 e^(x/2) sinh(x/2) = e^x − 1.
        let (a, b, l) = (0.5, 20.0, 0.025);
        let x: f64 = b * 0.1;
        let written = a * 2.0 * (x / 2.0).exp() * (x / 2.0).sinh();
        assert!((written - a * x.exp_m1()).abs() < 1e-14 * written);
        assert!(ForceExpression::Funk { a, b, slack_m: l }.text().starts_with("0.5*2*exp(20*max(d-0.025,0)/0.025/2)"));
    }
}
