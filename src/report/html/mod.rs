//! `report.html`: one self-contained page a lab reads to check a run —
//! provenance, the per-group answer with its interval and kind, the plots
//! (inline SVG), every interface in a sortable table, a gallery of crops
//! around each aggregate with the measurement drawn in place, warnings and
//! failed files. Pictures are inline (SVG, PNG as `data:` URIs), the style
//! and the few lines of script are in the page, and a Content-Security-
//! Policy forbids fetching anything, so the file opens anywhere (a USB
//! stick, a mail attachment) and looks the same.
//!
//! Wiring points for richer analyses: a group's estimate is read in
//! [`groups::group_estimate`] only; an interface row is built in
//! [`interface_rows`] and drawn by [`row_cells`] (add a column in both);
//! cell outlines go into [`gallery`]'s `crop_svg` beside the interfaces.

pub(crate) mod data_uri;
pub mod gallery;
pub(crate) mod groups;
pub mod provenance;

use crate::analysis::batch::PageReport;
use crate::error::Result;
use crate::inverse::bayes::PosteriorReport;
use crate::inverse::posterior::PosteriorKind;
use crate::inverse::{InvertReport, ResultKind};
use crate::io::atomic::write_text_atomic;
use crate::io::design::Design;
use crate::measure::contact_zone::FitQuality;
use crate::report::design_summary;
use crate::report::plot::{figure_svg, Figure};
use gallery::{crop_figure, GalleryPage};
use provenance::Provenance;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

const CSS: &str = include_str!("page.css");
const JS: &str = include_str!("page.js");
/// Nothing may be fetched: pictures are `data:` URIs, style and script inline.
const CSP: &str = "default-src 'none'; img-src data:; style-src 'unsafe-inline'; \
                   script-src 'unsafe-inline'; base-uri 'none'; form-action 'none'";

/// Everything a report shows.
#[derive(Debug, Clone)]
pub(crate) struct ReportInput<'a> {
    /// Page title.
    pub(crate) title: String,
    /// Version, command line, date, inputs and settings.
    pub(crate) provenance: Provenance,
    /// The analysis, one report per page.
    pub(crate) reports: &'a [PageReport],
    /// Pictures of the analysed pages.
    pub(crate) gallery: &'a [GalleryPage],
    /// The sample design, when there is one.
    pub(crate) design: Option<&'a Design>,
    /// The inversion, when one was run.
    pub(crate) inversion: Option<Estimates<'a>>,
    /// ε_ad per concentration of a rendered set (its truth), else empty.
    pub(crate) truth: &'a [(f64, f64)],
    /// Plots, in order (title, figure).
    pub(crate) plots: Vec<(String, Figure)>,
    /// Warnings the run raised.
    pub(crate) warnings: Vec<String>,
}

/// Text for HTML content and attribute values.
pub(crate) fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

/// Why an interface is doubtful.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Doubt {
    /// The sine fit explains the points poorly.
    PoorFit,
    /// Too few points for a trustworthy fit.
    ShortFit,
    /// The aggregate reaches the image edge.
    TouchesBorder,
    /// A flat contact.
    Flat,
    /// The inversion gave only an upper bound.
    UpperBound,
    /// The inversion gave only a lower bound.
    LowerBound,
    /// The inversion failed (or refused the row).
    Error,
}

impl Doubt {
    /// Every flag, in the order of the filter menu.
    pub(crate) const ALL: [Doubt; 7] = [
        Doubt::PoorFit,
        Doubt::ShortFit,
        Doubt::TouchesBorder,
        Doubt::Flat,
        Doubt::UpperBound,
        Doubt::LowerBound,
        Doubt::Error,
    ];

    /// Token in `data-doubt` and the filter.
    pub(crate) fn token(self) -> &'static str {
        match self {
            Doubt::PoorFit => "poor-fit",
            Doubt::ShortFit => "short-fit",
            Doubt::TouchesBorder => "touches-border",
            Doubt::Flat => "flat",
            Doubt::UpperBound => "upper-bound",
            Doubt::LowerBound => "lower-bound",
            Doubt::Error => "error",
        }
    }
}

/// The inversion a report shows: the posterior (the default) or the
/// per-row roots (`--method roots`).
#[derive(Debug, Clone, Copy)]
pub(crate) enum Estimates<'a> {
    /// Per-row roots and group means.
    Roots(&'a InvertReport),
    /// Per-cell and group posteriors.
    Posterior(&'a PosteriorReport),
}

/// What the inversion said of one interface, whichever method.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RowEstimate {
    /// The file of the row.
    pub(crate) file: Option<String>,
    /// The value, or the bound for a one-sided result (µJ/m²).
    pub(crate) eps_uj_m2: Option<f64>,
    /// The kind of result, in the tables' words.
    pub(crate) kind: &'static str,
    /// The flag it raises, if any.
    pub(crate) doubt: Option<Doubt>,
}

impl Estimates<'_> {
    /// One estimate per inversion row, in row order.
    pub(crate) fn rows(&self) -> Vec<RowEstimate> {
        match self {
            Estimates::Roots(r) => r
                .rows
                .iter()
                .map(|e| RowEstimate {
                    file: e.file.clone(),
                    eps_uj_m2: e.eps_ad_uj_m2,
                    kind: e.result.as_str(),
                    doubt: match e.result {
                        ResultKind::UpperBound => Some(Doubt::UpperBound),
                        ResultKind::LowerBound => Some(Doubt::LowerBound),
                        ResultKind::Error => Some(Doubt::Error),
                        _ => None,
                    },
                })
                .collect(),
            Estimates::Posterior(p) => p
                .cells
                .iter()
                .map(|c| {
                    let s = &c.summary;
                    let (eps, doubt) = match s.kind {
                        PosteriorKind::Interval => (s.median, None),
                        PosteriorKind::LowerBound => (s.ci95.0, Some(Doubt::LowerBound)),
                        PosteriorKind::UpperBound => (s.ci95.1, Some(Doubt::UpperBound)),
                        PosteriorKind::Unconstrained => (None, None),
                        PosteriorKind::Error => (None, Some(Doubt::Error)),
                    };
                    RowEstimate {
                        file: c.file.clone(),
                        eps_uj_m2: eps,
                        kind: s.kind.as_str(),
                        doubt,
                    }
                })
                .collect(),
        }
    }
}

/// One measured interface with what the inversion made of it.
#[derive(Debug, Clone)]
pub(crate) struct InterfaceRow<'a> {
    /// Index of the page among the analysed pages (anchor of its card).
    pub(crate) page: usize,
    /// The page report.
    pub(crate) report: &'a PageReport,
    /// Aggregate index on the page.
    pub(crate) aggregate: usize,
    /// The aggregate.
    pub(crate) agg: &'a crate::analysis::pipeline::AggregateResult,
    /// The interface.
    pub(crate) itf: &'a crate::analysis::pipeline::InterfaceResult,
    /// The inversion's row, when the run inverted it.
    pub(crate) eps: Option<RowEstimate>,
    /// Flags, sorted.
    pub(crate) doubts: Vec<Doubt>,
}

/// The interfaces of `reports` in table order, joined to the inversion's
/// rows. The inversion of a run has one row per interface, failed page
/// and page without interface, in this order
/// ([`crate::inverse::input::from_reports`]); rows are joined only when
/// their count and files agree.
pub(crate) fn interface_rows<'a>(
    reports: &'a [PageReport],
    inversion: Option<Estimates<'a>>,
) -> Vec<InterfaceRow<'a>> {
    let mut out = Vec::new();
    let mut inv_index = 0usize;
    let mut inv_slots: Vec<Option<usize>> = Vec::new();
    for (page, r) in reports.iter().enumerate() {
        match &r.outcome {
            Ok(aggs) if aggs.iter().any(|a| !a.interfaces.is_empty()) => {
                for (a, agg) in aggs.iter().enumerate() {
                    for itf in &agg.interfaces {
                        inv_slots.push(Some(inv_index));
                        inv_index += 1;
                        out.push(InterfaceRow {
                            page,
                            report: r,
                            aggregate: a,
                            agg,
                            itf,
                            eps: None,
                            doubts: Vec::new(),
                        });
                    }
                }
            }
            _ => inv_index += 1,
        }
    }
    let rows = inversion.map(|i| i.rows()).unwrap_or_default();
    let joined = rows.len() == inv_index
        && out.iter().zip(&inv_slots).all(|(row, slot)| {
            slot.and_then(|k| rows[k].file.as_deref())
                == Some(&row.report.file.display().to_string())
        });
    for (row, slot) in out.iter_mut().zip(&inv_slots) {
        if joined {
            row.eps = slot.map(|k| rows[k].clone());
        }
        let z = &row.itf.zone;
        let mut d = Vec::new();
        match z.quality {
            FitQuality::Good => {}
            FitQuality::Poor => d.push(Doubt::PoorFit),
            FitQuality::Short => d.push(Doubt::ShortFit),
        }
        if row.agg.touches_border {
            d.push(Doubt::TouchesBorder);
        }
        if z.flat {
            d.push(Doubt::Flat);
        }
        d.extend(row.eps.as_ref().and_then(|e| e.doubt));
        row.doubts = d;
    }
    out
}

fn tokens(d: &[Doubt]) -> String {
    d.iter().map(|d| d.token()).collect::<Vec<_>>().join(" ")
}

/// The group label of a file from the design (`agent c mg/ml [state]`).
fn group_of(design: Option<&Design>, file: &Path) -> String {
    design
        .and_then(|d| crate::io::design::match_row(d, file))
        .map(|r| {
            format!(
                "{} {} mg/ml {}",
                r.agent, r.concentration_mg_ml, r.cell_state
            )
            .trim()
            .to_string()
        })
        .unwrap_or_default()
}

/// The cells of one interface row after its identifying cells; `full`
/// adds the geometry columns of the interfaces table ([`ROW_HEAD`]), the
/// gallery's cards show the rest ([`CARD_HEAD`]).
fn row_cells(row: &InterfaceRow<'_>, full: bool) -> String {
    use groups::td_num;
    let z = &row.itf.zone;
    let mut s = format!(
        "<td>{}</td>{}<td class=\"n\">{:.2} – {:.2}</td>{}",
        z.shape.as_str(),
        td_num(Some(z.amplitude_um), 3),
        z.amplitude_min_um,
        z.amplitude_max_um,
        td_num(Some(z.wavelength_um), 2),
    );
    if full {
        s.push_str(&td_num(Some(z.contact_length_um), 2));
        s.push_str(&td_num(Some(z.cell_diameter_um), 2));
        s.push_str(&td_num(Some(z.r2), 3));
    }
    match &row.eps {
        Some(e) => {
            let _ = write!(s, "{}<td>{}</td>", td_num(e.eps_uj_m2, 2), e.kind);
        }
        None => s.push_str("<td class=\"n\" data-v=\"\">–</td><td>–</td>"),
    }
    let flags: String = row
        .doubts
        .iter()
        .map(|d| {
            format!(
                "<span class=\"flag\">{}</span>",
                d.token().replace('-', " ")
            )
        })
        .collect();
    let _ = write!(s, "<td>{flags}</td>");
    s
}

const CARD_HEAD: &str = "<th>class</th><th data-type=\"n\">A (µm)</th><th>A range (µm)</th>\
    <th data-type=\"n\">λ (µm)</th><th data-type=\"n\">ε<sub>ad</sub> (µJ/m²)</th><th>result</th><th>flags</th>";

const ROW_HEAD: &str = "<th>class</th><th data-type=\"n\">A (µm)</th><th>A range (µm)</th>\
    <th data-type=\"n\">λ (µm)</th><th data-type=\"n\">contact (µm)</th>\
    <th data-type=\"n\">cell Ø (µm)</th><th data-type=\"n\">R²</th>\
    <th data-type=\"n\">ε<sub>ad</sub> (µJ/m²)</th><th>result</th><th>flags</th>";

fn row_attrs(row: &InterfaceRow<'_>, group: &str) -> String {
    format!(
        "class=\"itf{}\" data-doubt=\"{}\" data-group=\"{}\" data-file=\"{}\"",
        if row.doubts.is_empty() {
            ""
        } else {
            " doubtful"
        },
        tokens(&row.doubts),
        escape(group),
        escape(&row.report.file.display().to_string())
    )
}

/// Write the report to `path` (atomically).
pub(crate) fn write_report(path: &Path, input: &ReportInput<'_>) -> Result<()> {
    write_text_atomic(path, &render(input)?)
}

/// The whole page.
pub(crate) fn render(input: &ReportInput<'_>) -> Result<String> {
    let mut h = String::with_capacity(1 << 20);
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <meta http-equiv=\"Content-Security-Policy\" content=\"{CSP}\">\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
         <title>{}</title><style>{CSS}</style>\
         <script>document.addEventListener('securitypolicyviolation',function(){{\
         var e=document.documentElement;e.setAttribute('data-csp-violations',\
         (+e.getAttribute('data-csp-violations')||0)+1);}});</script></head><body>\n",
        escape(&input.title)
    );
    let rows = interface_rows(input.reports, input.inversion);
    let failed: Vec<&PageReport> = input.reports.iter().filter(|r| r.failed()).collect();
    let doubtful = rows.iter().filter(|r| !r.doubts.is_empty()).count();
    let _ = writeln!(
        h,
        "<h1>{}</h1><p class=\"lead\">{} pages, {} interfaces ({} flagged doubtful), \
         {} failed · {} · {}</p>",
        escape(&input.title),
        input.reports.len() - failed.len(),
        rows.len(),
        doubtful,
        failed.len(),
        escape(&input.provenance.version),
        escape(&input.provenance.date_utc)
    );
    h.push_str(&results_section(input));
    h.push_str(&plots_section(&input.plots)?);
    h.push_str(&interfaces_section(input, &rows));
    h.push_str(&gallery_section(input, &rows));
    h.push_str(&problems_section(&input.warnings, &failed));
    h.push_str(&provenance_section(&input.provenance));
    let _ = write!(h, "<script>{JS}</script>\n</body></html>\n");
    Ok(h)
}

fn results_section(input: &ReportInput<'_>) -> String {
    let mut h = String::from("<section id=\"results\"><h2>Results per group</h2>\n");
    match input.inversion {
        Some(Estimates::Posterior(p)) if !p.groups.is_empty() => {
            h.push_str(
                "<p class=\"lead\">ε<sub>ad</sub> per group: the posterior of the product of the \
                 cells' likelihoods (each over its two cells' τ, measured or from the prior) under a \
                 flat prior on the forward table's range; median, mean and the 68% / 95% credible \
                 intervals. A posterior that runs to the prior's upper edge is a lower bound (its \
                 one-sided 95% bound is shown), one that runs to zero an upper bound.</p>",
            );
            h.push_str(&groups::posterior_groups_table_html(&p.groups, input.truth));
        }
        Some(Estimates::Roots(inv)) if !inv.groups.is_empty() => {
            h.push_str(
                "<p class=\"lead\">ε<sub>ad</sub>: the group mean of the cells that gave a value, \
                 with the 95% bootstrap interval of the mean; a group without values states the \
                 mean of its bounds (kind lower_bound / upper_bound). Flat contacts give upper \
                 bounds, amplitudes beyond the curve lower bounds; both are counted, not averaged in.</p>",
            );
            h.push_str(&groups::groups_table_html(&inv.groups, input.truth));
        }
        _ => match input.design {
            Some(design) => {
                let groups = design_summary::summarize(design, input.reports);
                h.push_str(
                    "<table id=\"groups\" class=\"sortable\"><thead><tr><th>agent</th>\
                     <th data-type=\"n\">c (mg/ml)</th><th>cell state</th><th data-type=\"n\">files</th>\
                     <th data-type=\"n\">interfaces</th><th data-type=\"n\">mean A (µm)</th>\
                     <th data-type=\"n\">SE (µm)</th><th data-type=\"n\">sigmoid</th>\
                     <th data-type=\"n\">male-female</th><th data-type=\"n\">parachute</th></tr></thead><tbody>",
                );
                for g in &groups {
                    let _ = write!(
                        h,
                        "<tr><td>{}</td>{}<td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td>{}{}{}{}{}</tr>",
                        escape(&g.agent),
                        groups::td_num(Some(g.concentration_mg_ml), 1),
                        escape(&g.cell_state),
                        g.n_files,
                        g.n,
                        groups::td_num(Some(g.mean_amplitude_um), 3),
                        groups::td_num(Some(g.se_amplitude_um), 3),
                        groups::td_num(Some(g.fractions[0]), 2),
                        groups::td_num(Some(g.fractions[1]), 2),
                        groups::td_num(Some(g.fractions[2]), 2),
                    );
                }
                h.push_str("</tbody></table>\n");
            }
            None => h.push_str("<p>No sample design given: no groups.</p>\n"),
        },
    }
    h.push_str("</section>\n");
    h
}

fn plots_section(plots: &[(String, Figure)]) -> Result<String> {
    if plots.is_empty() {
        return Ok(String::new());
    }
    let mut h = String::from("<section id=\"plots\"><h2>Plots</h2><div class=\"plots\">\n");
    for (title, fig) in plots {
        let _ = writeln!(
            h,
            "<figure title=\"{}\">{}</figure>",
            escape(title),
            strip_xml_prolog(&figure_svg(fig)?)
        );
    }
    h.push_str("</div></section>\n");
    Ok(h)
}

fn strip_xml_prolog(svg: &str) -> &str {
    match svg.find("<svg") {
        Some(i) => &svg[i..],
        None => svg,
    }
}

fn filter_bar(input: &ReportInput<'_>) -> String {
    let mut groups: Vec<String> = input
        .reports
        .iter()
        .map(|r| group_of(input.design, &r.file))
        .filter(|g| !g.is_empty())
        .collect();
    groups.dedup();
    let mut h = String::from(
        "<div id=\"filters\"><label><input type=\"checkbox\" id=\"f-doubtful\"> doubtful only</label>\
         <label>flag <select id=\"f-flag\"><option value=\"\">any</option>",
    );
    for d in Doubt::ALL {
        let _ = write!(
            h,
            "<option value=\"{}\">{}</option>",
            d.token(),
            d.token().replace('-', " ")
        );
    }
    h.push_str(
        "</select></label><label>group <select id=\"f-group\"><option value=\"\">all</option>",
    );
    for g in &groups {
        let _ = write!(h, "<option value=\"{0}\">{0}</option>", escape(g));
    }
    h.push_str(
        "</select></label><label>file <input id=\"f-q\" type=\"search\" size=\"16\"></label>\
         <span id=\"f-count\"></span></div>\n",
    );
    h
}

fn interfaces_section(input: &ReportInput<'_>, rows: &[InterfaceRow<'_>]) -> String {
    let mut h = String::from(
        "<section id=\"measurements\"><h2>Interfaces</h2>\
         <p class=\"lead\">Click a column to sort; the filter applies here and to the gallery. \
         A range: the amplitude over the fit windows; doubtful rows are shaded.</p>\n",
    );
    h.push_str(&filter_bar(input));
    let _ = writeln!(
        h,
        "<table id=\"interfaces\" class=\"sortable\"><thead><tr><th>file</th><th>page</th>\
         <th data-type=\"n\">agg.</th><th data-type=\"n\">itf.</th>{ROW_HEAD}</tr></thead><tbody>"
    );
    for row in rows {
        let group = group_of(input.design, &row.report.file);
        let _ = writeln!(
            h,
            "<tr {}><td><a href=\"#p{}\">{}</a></td><td>{}</td><td class=\"n\" data-v=\"{}\">{}</td>\
             <td class=\"n\" data-v=\"{}\">{}</td>{}</tr>",
            row_attrs(row, &group),
            row.page,
            escape(&row.report.file.display().to_string()),
            escape(&row.report.origin.label()),
            row.aggregate,
            row.aggregate,
            row.itf.index,
            row.itf.index,
            row_cells(row, true)
        );
    }
    h.push_str("</tbody></table></section>\n");
    h
}

fn gallery_section(input: &ReportInput<'_>, rows: &[InterfaceRow<'_>]) -> String {
    let mut h = String::from(
        "<section><h2>Gallery</h2><p class=\"lead legend\">\
         <span><i class=\"sw\" style=\"background:#ffdc00\"></i>measured interface</span>\
         <span><i class=\"sw\" style=\"background:#ff3030\"></i>fitted sine</span>\
         <span><i class=\"sw\" style=\"background:#00e000\"></i>junctions</span>\
         <span><i class=\"sw\" style=\"background:#4696ff\"></i>skeleton</span>\
         numbers: interface index</p><div id=\"gallery\">\n",
    );
    let pictures: HashMap<(&Path, &str), &GalleryPage> = input
        .gallery
        .iter()
        .map(|g| ((g.file.as_path(), g.label.as_str()), g))
        .collect();
    for (page, r) in input.reports.iter().enumerate() {
        if r.failed() {
            continue;
        }
        let label = r.origin.label();
        let file = r.file.display().to_string();
        let group = group_of(input.design, &r.file);
        let mine: Vec<&InterfaceRow> = rows.iter().filter(|x| x.page == page).collect();
        let mut doubts: Vec<Doubt> = mine.iter().flat_map(|x| x.doubts.iter().copied()).collect();
        doubts.sort();
        doubts.dedup();
        let _ = write!(
            h,
            "<div class=\"card{}\" id=\"p{page}\" data-doubt=\"{}\" data-group=\"{}\" data-file=\"{}\">\
             <h3>{} · {}{}</h3>",
            if doubts.is_empty() { "" } else { " doubtful" },
            tokens(&doubts),
            escape(&group),
            escape(&file),
            escape(&file),
            escape(&label),
            if group.is_empty() {
                String::new()
            } else {
                format!(" · {}", escape(&group))
            }
        );
        if let Some(g) = pictures.get(&(r.file.as_path(), label.as_str())) {
            for crop in &g.crops {
                h.push_str(&crop_figure(&format!("p{page}"), &file, &label, crop));
            }
        }
        if mine.is_empty() {
            h.push_str("<p>No interface measured on this page.</p>");
        } else {
            let _ = write!(
                h,
                "<table><thead><tr><th>agg.</th><th>itf.</th>{CARD_HEAD}</tr></thead><tbody>"
            );
            for row in mine {
                let _ = write!(
                    h,
                    "<tr {}><td class=\"n\">{}</td><td class=\"n\">{}</td>{}</tr>",
                    row_attrs(row, &group),
                    row.aggregate,
                    row.itf.index,
                    row_cells(row, false)
                );
            }
            h.push_str("</tbody></table>");
        }
        h.push_str("</div>\n");
    }
    h.push_str("</div></section>\n");
    h
}

fn problems_section(warnings: &[String], failed: &[&PageReport]) -> String {
    let mut h = String::from("<section id=\"problems\"><h2>Warnings</h2>");
    if warnings.is_empty() {
        h.push_str("<p>None.</p>");
    } else {
        h.push_str("<ul class=\"warnings\">");
        for w in warnings {
            let _ = write!(h, "<li>{}</li>", escape(w));
        }
        h.push_str("</ul>");
    }
    h.push_str("<h2>Failed files</h2>");
    if failed.is_empty() {
        h.push_str("<p>None.</p>");
    } else {
        h.push_str("<ul class=\"failed\">");
        for r in failed {
            let page = r
                .origin
                .page
                .map(|p| format!(" (page {p})"))
                .unwrap_or_default();
            let _ = write!(
                h,
                "<li>{}{page}: {}</li>",
                escape(&r.file.display().to_string()),
                escape(r.outcome.as_ref().err().map(String::as_str).unwrap_or(""))
            );
        }
        h.push_str("</ul>");
    }
    h.push_str("</section>\n");
    h
}

fn provenance_section(p: &Provenance) -> String {
    let mut h = format!(
        "<section id=\"provenance\"><h2>Inputs and provenance</h2><table>\
         <tr><th>tool</th><td>{}</td></tr><tr><th>date</th><td>{}</td></tr>\
         <tr><th>command line</th><td><code>{}</code></td></tr>",
        escape(&p.version),
        escape(&p.date_utc),
        escape(&p.command_line)
    );
    for (k, v) in &p.entries {
        let _ = write!(h, "<tr><th>{}</th><td>{}</td></tr>", escape(k), escape(v));
    }
    h.push_str("</table>");
    for (k, v) in &p.blocks {
        let _ = write!(
            h,
            "<details><summary>{}</summary><pre>{}</pre></details>",
            escape(k),
            escape(v)
        );
    }
    h.push_str("</section>\n");
    h
}
