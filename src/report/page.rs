//! The page around the sections: head and style, the run description, the
//! navigation, the summary table, then each section's figures and reading.

use std::fmt::Write as _;

use super::ReportSpec;
use crate::experiment::{Estimate, ExperimentOutput};

/// One section of the page: its figures (SVG, caption) and the paragraph
/// that reads them.
pub(super) struct Section {
    pub id: &'static str,
    pub title: String,
    pub figures: Vec<(String, String)>,
    pub reading: String,
}

pub(super) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// An estimate with its interval, no decimals.
pub(super) fn e0(e: &Estimate) -> String {
    format!("{:.0} [{:.0}, {:.0}]", e.mean, e.lo, e.hi)
}

/// An estimate with its interval, two decimals.
pub(super) fn e2(e: &Estimate) -> String {
    format!("{:.2} [{:.2}, {:.2}]", e.mean, e.lo, e.hi)
}

/// The whole page.
pub(super) fn page(spec: &ReportSpec, exp: &ExperimentOutput, sections: &[Section]) -> String {
    let mut h = String::new();
    head(&mut h, spec, exp);
    for s in sections {
        let _ = write!(h, "<a href=\"#{}\">{}</a>", s.id, esc(&s.title));
    }
    h.push_str("</nav>\n");
    summary_table(&mut h, exp);
    for s in sections {
        section(&mut h, s);
    }
    h.push_str("</body></html>\n");
    h
}

/// The document head, the title and the paragraph that says what was run,
/// up to the opened `<nav>`.
fn head(h: &mut String, spec: &ReportSpec, exp: &ExperimentOutput) {
    let title = format!("uavsearch report: {}", spec.mission.name);
    let _ = write!(
        h,
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
         <title>{t}</title><style>\
         body{{font:16px/1.5 system-ui,sans-serif;max-width:60rem;margin:2rem auto;padding:0 1rem;color:#222}}\
         h1{{font-size:1.6rem}}h2{{font-size:1.25rem;margin-top:2.5rem;border-bottom:1px solid #ccc}}\
         figure{{margin:1rem 0}}figure svg{{max-width:100%;height:auto;border:1px solid #eee}}\
         figcaption{{font-size:.9rem;color:#555}}table{{border-collapse:collapse;font-size:.9rem}}\
         td,th{{border:1px solid #ccc;padding:.2rem .5rem;text-align:right}}th:first-child,td:first-child{{text-align:left}}\
         nav a{{margin-right:1rem}}</style></head><body>\n<h1>{t}</h1>\n",
        t = esc(&title)
    );
    let _ = write!(
        h,
        "<p>uavsearch {v}, mission <code>{src}</code>, {runs} runs per variant (seeds {s0}..{s1}), {d} s simulated each. \
         Made with <code>uavsearch report {src} --runs {runs}</code>; every number below comes from those runs. \
         Intervals are 95%: bootstrap for means (seeded, reproducible), Wilson for shares, Student-t for the bands of curves.</p>\n<nav>",
        v = env!("CARGO_PKG_VERSION"),
        src = esc(&spec.source),
        runs = exp.runs,
        s0 = exp.seed_base,
        s1 = exp.seed_base + exp.runs as u64 - 1,
        d = exp.duration,
    );
}

/// Every variant's summary with its intervals.
fn summary_table(h: &mut String, exp: &ExperimentOutput) {
    h.push_str("<h2 id=\"summary\">Summary table</h2>\n<table><tr><th>variant</th><th>all found</th><th>time all found (s)</th><th>POS AUC (s)</th><th>uncertainty AUC (s)</th><th>targets found</th></tr>\n");
    for v in &exp.variants {
        let m = &v.summary;
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(&v.name),
            e2(&m.all_found_share),
            e0(&m.time_all_found_mean),
            e0(&m.pos_auc_mean),
            e0(&m.uncertainty_auc_mean),
            e2(&m.targets_found_mean)
        );
    }
    h.push_str("</table>\n");
}

fn section(h: &mut String, s: &Section) {
    let _ = writeln!(h, "<section id=\"{}\"><h2>{}</h2>", s.id, esc(&s.title));
    for (svg, caption) in &s.figures {
        let _ = writeln!(
            h,
            "<figure>{svg}<figcaption>{}</figcaption></figure>",
            esc(caption)
        );
    }
    let _ = writeln!(h, "<p class=\"reading\">{}</p></section>", esc(&s.reading));
}
