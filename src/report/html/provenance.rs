//! Where a report came from: the tool's version, the command line, the
//! date (UTC), and the inputs and settings as name/value pairs and text
//! blocks (the model file's values, the pipeline's settings).

use std::time::{SystemTime, UNIX_EPOCH};

/// The provenance section of a report.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Provenance {
    /// `rouleau <version>`.
    pub(crate) version: String,
    /// The command line of this process.
    pub(crate) command_line: String,
    /// Date and time the report was written, UTC (`YYYY-MM-DD HH:MM:SS UTC`).
    pub(crate) date_utc: String,
    /// Inputs and settings, one line each.
    pub(crate) entries: Vec<(String, String)>,
    /// Longer values shown as preformatted text (model file, settings).
    pub(crate) blocks: Vec<(String, String)>,
}

impl Provenance {
    /// The provenance of this process, now, with `entries` and `blocks`.
    pub(crate) fn now(entries: Vec<(String, String)>, blocks: Vec<(String, String)>) -> Self {
        let secs = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_secs() as i64)
            .unwrap_or(0);
        Provenance {
            version: format!("rouleau {}", env!("CARGO_PKG_VERSION")),
            command_line: std::env::args().collect::<Vec<_>>().join(" "),
            date_utc: utc_date(secs),
            entries,
            blocks,
        }
    }
}

/// `YYYY-MM-DD HH:MM:SS UTC` of a Unix time: the proleptic Gregorian
/// calendar from the day count (Hinnant's days-to-civil algorithm).
pub(crate) fn utc_date(unix_secs: i64) -> String {
    let (days, rem) = (unix_secs.div_euclid(86_400), unix_secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02} {:02}:{:02}:{:02} UTC",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Known instants: the epoch, a leap day, the end of a century year.
    #[test]
    fn dates_of_known_instants() {
        assert_eq!(utc_date(0), "1970-01-01 00:00:00 UTC");
        assert_eq!(utc_date(951_782_400), "2000-02-29 00:00:00 UTC");
        assert_eq!(utc_date(978_307_199), "2000-12-31 23:59:59 UTC");
        assert_eq!(utc_date(1_709_210_096), "2024-02-29 12:34:56 UTC");
    }
}
