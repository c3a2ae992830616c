//! Parsing of number lists on the command line: `1,2,3` or `start:stop:step`
//! (inclusive of `stop` within a tolerance), or a mix (`0:2:0.5,3.1`).

/// Parse a comma-separated list whose items are numbers or `start:stop:step` ranges.
pub fn parse_list(text: &str) -> Result<Vec<f64>, String> {
    let mut out = Vec::new();
    for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let parts: Vec<&str> = item.split(':').collect();
        match parts.as_slice() {
            [v] => out.push(number(v)?),
            [a, b, step] => {
                let (a, b, step) = (number(a)?, number(b)?, number(step)?);
                if step.is_nan() || step <= 0.0 || b < a {
                    return Err(format!("range `{item}` needs start <= stop and step > 0"));
                }
                let n = ((b - a) / step + 1e-9).floor() as usize;
                if n > 100_000 {
                    return Err(format!("range `{item}` has more than 100000 values"));
                }
                out.extend((0..=n).map(|i| a + step * i as f64));
            }
            _ => return Err(format!("`{item}` is neither a number nor start:stop:step")),
        }
    }
    if out.is_empty() {
        return Err("empty list".into());
    }
    Ok(out)
}

fn number(s: &str) -> Result<f64, String> {
    s.trim()
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| format!("`{s}` is not a finite number"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_and_ranges() {
        assert_eq!(parse_list("1, 2.5,3").unwrap(), vec![1.0, 2.5, 3.0]);
        assert_eq!(
            parse_list("0:1:0.25").unwrap(),
            vec![0.0, 0.25, 0.5, 0.75, 1.0]
        );
        assert_eq!(parse_list("0:8.23:0.25").unwrap().len(), 33);
        assert!(parse_list("1:0:1").is_err());
        assert!(parse_list("a").is_err());
        assert!(parse_list("").is_err());
        assert!(parse_list("nan").is_err());
    }
}
