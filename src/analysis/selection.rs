//! Which series and channel of a file to analyse (`--series`, `--channel`).
//! Pages within the chosen channel are [`super::batch::PageSelect`].

/// `--channel`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ChannelSelect {
    /// The most membrane-like channel ([`super::membrane_channel`]), per series.
    #[default]
    Auto,
    /// Channel N, 0-based.
    Index(usize),
}

impl std::str::FromStr for ChannelSelect {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "auto" => Ok(ChannelSelect::Auto),
            n => n
                .parse()
                .map(ChannelSelect::Index)
                .map_err(|_| format!("--channel must be auto or a channel number, not {s:?}")),
        }
    }
}

/// `--series`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum SeriesSelect {
    /// Every series.
    #[default]
    All,
    /// Series N, 0-based.
    Index(usize),
    /// The series with this name (or whose path in the file ends with it).
    Name(String),
}

impl std::str::FromStr for SeriesSelect {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let t = s.trim();
        if t.eq_ignore_ascii_case("all") {
            Ok(SeriesSelect::All)
        } else if let Ok(n) = t.parse() {
            Ok(SeriesSelect::Index(n))
        } else if t.is_empty() {
            Err("--series must be all, a series number or a name".into())
        } else {
            Ok(SeriesSelect::Name(t.to_string()))
        }
    }
}

impl SeriesSelect {
    /// The series of `names` (in file order) this selects, or why none.
    pub(crate) fn choose(&self, names: &[String]) -> Result<Vec<usize>, String> {
        match self {
            SeriesSelect::All => Ok((0..names.len()).collect()),
            SeriesSelect::Index(n) if *n < names.len() => Ok(vec![*n]),
            SeriesSelect::Index(n) => Err(format!(
                "series {n} requested, the file has {} series",
                names.len()
            )),
            SeriesSelect::Name(want) => {
                let hit: Vec<usize> = (0..names.len())
                    .filter(|&i| {
                        let n = &names[i];
                        n == want || n.rsplit('/').next() == Some(want.as_str())
                    })
                    .collect();
                if hit.is_empty() {
                    let listed: Vec<String> = names.iter().map(|n| format!("{n:?}")).collect();
                    Err(format!(
                        "no series named {want:?} (the file has {})",
                        listed.join(", ")
                    ))
                } else {
                    Ok(hit)
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_choose() {
        assert_eq!("auto".parse::<ChannelSelect>(), Ok(ChannelSelect::Auto));
        assert_eq!("1".parse::<ChannelSelect>(), Ok(ChannelSelect::Index(1)));
        assert!("x".parse::<ChannelSelect>().is_err());
        let names = vec!["A/TileScan_001".to_string(), "Series002".to_string()];
        assert_eq!(
            "all".parse::<SeriesSelect>().unwrap().choose(&names),
            Ok(vec![0, 1])
        );
        assert_eq!(
            "1".parse::<SeriesSelect>().unwrap().choose(&names),
            Ok(vec![1])
        );
        let by_name: SeriesSelect = "TileScan_001".parse().unwrap();
        assert_eq!(by_name.choose(&names), Ok(vec![0]));
        assert!(SeriesSelect::Index(5)
            .choose(&names)
            .unwrap_err()
            .contains("2 series"));
        let missing = SeriesSelect::Name("x".into()).choose(&names).unwrap_err();
        assert!(missing.contains("\"Series002\""), "{missing}");
    }
}
