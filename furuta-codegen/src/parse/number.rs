//! Decimal literals read exactly: the DSL's numbers are rationals, never rounded through `f64`.

use num_bigint::BigInt;
use num_rational::BigRational;

/// Largest power of ten a decimal literal may carry (after trailing zeros of its fraction are
/// dropped): beyond it the value is far outside `f64` anyway, and reading it exactly would cost
/// unbounded time and memory.
pub const MAX_DECIMAL_EXPONENT: i64 = 400;

/// Parses a decimal literal (`0.25`, `3`, `1e-3`, `2.5E4`) into an exact rational; `None` when it
/// is not one, or its exponent exceeds [`MAX_DECIMAL_EXPONENT`].
pub fn parse_decimal(text: &str) -> Option<BigRational> {
    let text = text.replace('_', "");
    let (mantissa, exp) = match text.find(['e', 'E']) {
        Some(i) => (&text[..i], text[i + 1..].parse::<i64>().ok()?),
        None => (&text[..], 0),
    };
    let (int_part, frac_part) = match mantissa.find('.') {
        Some(i) => (&mantissa[..i], mantissa[i + 1..].trim_end_matches('0')),
        None => (mantissa, ""),
    };
    let digits = format!("{int_part}{frac_part}");
    if digits.is_empty() || !digits.chars().all(|c| c.is_ascii_digit()) {
        return None;
    }
    let n: BigInt = digits.parse().ok()?;
    let scale = exp.checked_sub(frac_part.len() as i64)?;
    if scale.abs() > MAX_DECIMAL_EXPONENT {
        return None;
    }
    let ten = BigInt::from(10);
    let r = if scale >= 0 {
        BigRational::from_integer(n * num_traits::pow(ten, scale as usize))
    } else {
        BigRational::new(n, num_traits::pow(ten, (-scale) as usize))
    };
    Some(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimal_exponents_at_the_limits_do_not_overflow() {
        // Found by the never-panic fuzzing: `1.5e-2147483648` overflowed the exponent arithmetic.
        for t in [
            "1.5e-2147483648",
            "1e-2147483648",
            "1e2147483647",
            "1e99999999999",
            "1e401",
        ] {
            assert_eq!(parse_decimal(t), None, "{t}");
        }
        assert_eq!(
            parse_decimal("1e400"),
            Some(BigRational::from_integer(num_traits::pow(
                BigInt::from(10),
                400
            )))
        );
        assert_eq!(
            parse_decimal("2.5e-3"),
            Some(BigRational::new(1.into(), 400.into()))
        );
        // Trailing zeros of the fraction do not count against the limit.
        let long = format!("0.5{}", "0".repeat(1000));
        assert_eq!(
            parse_decimal(&long),
            Some(BigRational::new(1.into(), 2.into()))
        );
    }

    #[test]
    fn decimals_are_exact() {
        assert_eq!(
            parse_decimal("0.25"),
            Some(BigRational::new(1.into(), 4.into()))
        );
        assert_eq!(
            parse_decimal("1e-3"),
            Some(BigRational::new(1.into(), 1000.into()))
        );
        assert_eq!(
            parse_decimal("2.5E2"),
            Some(BigRational::from_integer(250.into()))
        );
        assert_eq!(parse_decimal("x"), None);
    }
}
