//! The report: `report.md` and `report.html` listing every figure next to the thesis figure
//! it reproduces, a one-line caption, the headline numbers and what each experiment cost
//! (wall and CPU time, by stage; also in `cost.csv`). The HTML page references
//! the PNGs by relative path and needs nothing online.

use std::fmt::Write as _;
use std::path::Path;

use dsgrid_io::temp::write_atomic;

use crate::cost::Cost;
use crate::output::ExperimentReport;
use crate::EvalError;

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Text with the report's inline Markdown — `code` and **bold** — as HTML (escaped first;
/// an unpaired marker stays as written).
fn inline(s: &str) -> String {
    let mut out = escape(s);
    for (mark, open, close) in [("`", "<code>", "</code>"), ("**", "<b>", "</b>")] {
        let parts: Vec<&str> = out.split(mark).collect();
        if parts.len() < 3 {
            continue;
        }
        let mut text = String::new();
        let pairs = (parts.len() - 1) / 2;
        for (k, part) in parts.iter().enumerate() {
            if k > 0 {
                text.push_str(if k > 2 * pairs {
                    mark
                } else if k % 2 == 1 {
                    open
                } else {
                    close
                });
            }
            text.push_str(part);
        }
        out = text;
    }
    out
}

/// The thesis figure a figure or claim reproduces, blank where none ("—").
fn thesis(t: &str) -> &str {
    if t == "—" {
        ""
    } else {
        t
    }
}

/// The files and folders an experiment wrote (its folder's entries, sorted): (the path
/// relative to the report, the name shown — a folder's with a trailing `/`).
fn outputs(root: &Path, id: &str) -> Vec<(String, String)> {
    let mut names: Vec<String> = std::fs::read_dir(root.join(id))
        .map(|d| {
            d.filter_map(Result::ok)
                .map(|e| {
                    let name = e.file_name().to_string_lossy().into_owned();
                    if e.path().is_dir() {
                        format!("{name}/")
                    } else {
                        name
                    }
                })
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
        .into_iter()
        .map(|n| (format!("{id}/{n}"), n))
        .collect()
}

/// A figure's image alt text: its caption's first clause.
fn alt(caption: &str) -> &str {
    caption.split(':').next().unwrap_or("figure")
}

/// The headline rows of each experiment's cost: (quantity, value).
fn cost_rows(c: &Cost) -> Vec<(String, String)> {
    let mut rows = vec![(
        "cost: wall / CPU time, s".to_string(),
        format!("{:.1} / {:.1}", c.wall_s, c.cpu_s),
    )];
    if !c.stages.is_empty() {
        rows.push((
            "cost by stage: CPU time, s".to_string(),
            crate::cost::stages_summary(c),
        ));
    }
    rows
}

/// The rows of the table of what each experiment cost — experiment, wall s, CPU s, stages —
/// and their sum, for both pages.
fn cost_table(costs: &[Cost], skipped: &[&str]) -> Vec<[String; 4]> {
    let mut rows: Vec<[String; 4]> = costs
        .iter()
        .map(|c| {
            [
                c.id.clone(),
                format!("{:.1}", c.wall_s),
                format!("{:.1}", c.cpu_s),
                if skipped.contains(&c.id.as_str()) {
                    "skipped (no real captures)".into()
                } else {
                    crate::cost::stages_summary(c)
                },
            ]
        })
        .collect();
    let (w, u): (f64, f64) = costs
        .iter()
        .map(|c| (c.wall_s, c.cpu_s))
        .fold((0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
    rows.push([
        "all".into(),
        format!("{w:.1}"),
        format!("{u:.1}"),
        String::new(),
    ]);
    rows
}

/// Writes `root/report.md`, `root/report.html`, `root/cost.csv` (what each experiment
/// cost, [`crate::cost`]; its rows also in the headline table) and `root/claims.csv` (the
/// claims and the effects they were decided on, [`crate::claims_csv`]).
pub fn write(
    root: &Path,
    title: &str,
    preface: &str,
    reports: &[ExperimentReport],
    costs: &[Cost],
) -> Result<(), EvalError> {
    let md = markdown(root, (title, preface), reports, costs);
    let html = html(root, (title, preface), reports, costs);
    write_atomic(&root.join("report.md"), md.as_bytes())?;
    write_atomic(&root.join("report.html"), html.as_bytes())?;
    write_atomic(&root.join("cost.csv"), crate::cost::csv(costs).as_bytes())?;
    write_atomic(
        &root.join("claims.csv"),
        crate::claims_csv::csv(reports).as_bytes(),
    )?;
    Ok(())
}

/// The experiments skipped (their reports) and their ids.
fn skipped(reports: &[ExperimentReport]) -> (Vec<&ExperimentReport>, Vec<&str>) {
    let skipped: Vec<&ExperimentReport> = reports.iter().filter(|r| r.skipped.is_some()).collect();
    let ids = skipped.iter().map(|r| r.id.as_str()).collect();
    (skipped, ids)
}

/// `report.md`.
fn markdown(
    root: &Path,
    (title, preface): (&str, &str),
    reports: &[ExperimentReport],
    costs: &[Cost],
) -> String {
    let cost_of = |id: &str| costs.iter().find(|c| c.id == id).map(cost_rows);
    let (skipped, skipped_ids) = skipped(reports);
    let mut md = format!("# {title}\n\n{preface}\n\n## The thesis's claims\n\n| claim | thesis | measured in this run | verdict | section |\n|---|---|---|---|---|\n");
    for r in reports {
        for c in &r.claims {
            let _ = writeln!(
                md,
                "| {} | {} | {} | **{}** | [{}](#{}) |",
                c.claim,
                thesis(&c.figure),
                c.measured,
                c.verdict.as_str(),
                r.id,
                r.id
            );
        }
    }
    if !skipped.is_empty() {
        md.push_str("\n## Skipped\n\n");
        for r in &skipped {
            let _ = writeln!(md, "- `{}`: {}", r.id, r.skipped.as_deref().unwrap_or(""));
        }
    }
    md.push_str("\n## Headline numbers\n\n| experiment | quantity | value |\n|---|---|---:|\n");
    for r in reports {
        for (q, v) in r.headline.iter().chain(&cost_of(&r.id).unwrap_or_default()) {
            let _ = writeln!(md, "| {} | {} | {} |", r.id, q, v);
        }
    }
    md.push_str("\n## What each experiment cost\n\n| experiment | wall, s | CPU, s | stages: CPU, s |\n|---|---:|---:|---|\n");
    for [id, wall, cpu, stages] in cost_table(costs, &skipped_ids) {
        let _ = writeln!(md, "| {id} | {wall} | {cpu} | {stages} |");
    }
    for r in reports {
        let _ = write!(
            md,
            "\n<a id=\"{}\"></a>\n\n## {} (`{}`)\n\n",
            r.id, r.title, r.id
        );
        for n in r.skipped.iter().chain(&r.notes) {
            let _ = writeln!(md, "{n}\n");
        }
        for fig in &r.figures {
            let lead = match thesis(&fig.thesis) {
                "" => String::new(),
                t => format!("**{t}** — "),
            };
            let _ = write!(
                md,
                "{lead}{}\n\n![{}]({})\n\n",
                fig.caption,
                alt(&fig.caption),
                fig.png
            );
        }
        let files = outputs(root, &r.id);
        if !files.is_empty() {
            let links: Vec<String> = files
                .iter()
                .map(|(path, name)| format!("[{name}]({path})"))
                .collect();
            let _ = writeln!(md, "Outputs: {}\n", links.join(", "));
        }
    }
    md
}

/// `report.html`.
fn html(
    root: &Path,
    (title, preface): (&str, &str),
    reports: &[ExperimentReport],
    costs: &[Cost],
) -> String {
    let cost_of = |id: &str| costs.iter().find(|c| c.id == id).map(cost_rows);
    let (skipped, skipped_ids) = skipped(reports);
    let mut html = format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{t}</title>\n<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}}table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:3px 8px}}td.v{{text-align:right}}figure{{margin:1.5em 0}}img{{max-width:100%;border:1px solid #ddd}}figcaption{{color:#444}}</style></head><body>\n<h1>{t}</h1>\n<p>{p}</p>\n<h2>The thesis's claims</h2>\n<table><tr><th>claim</th><th>thesis</th><th>measured in this run</th><th>verdict</th><th>section</th></tr>\n",
        t = escape(title),
        p = escape(preface)
    );
    for r in reports {
        for c in &r.claims {
            let _ = writeln!(
                html,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td><b>{}</b></td><td><a href=\"#{}\">{}</a></td></tr>",
                inline(&c.claim),
                escape(thesis(&c.figure)),
                inline(&c.measured),
                c.verdict.as_str(),
                escape(&r.id),
                escape(&r.id)
            );
        }
    }
    html.push_str("</table>\n");
    if !skipped.is_empty() {
        html.push_str("<h2>Skipped</h2>\n<ul>\n");
        for r in &skipped {
            let _ = writeln!(
                html,
                "<li><code>{}</code>: {}</li>",
                escape(&r.id),
                inline(r.skipped.as_deref().unwrap_or(""))
            );
        }
        html.push_str("</ul>\n");
    }
    html.push_str("<h2>Headline numbers</h2>\n<table><tr><th>experiment</th><th>quantity</th><th>value</th></tr>\n");
    for r in reports {
        for (q, v) in r.headline.iter().chain(&cost_of(&r.id).unwrap_or_default()) {
            let _ = writeln!(
                html,
                "<tr><td>{}</td><td>{}</td><td class=\"v\">{}</td></tr>",
                escape(&r.id),
                escape(q),
                escape(v)
            );
        }
    }
    html.push_str("</table>\n<h2>What each experiment cost</h2>\n<table><tr><th>experiment</th><th>wall, s</th><th>CPU, s</th><th>stages: CPU, s</th></tr>\n");
    for [id, wall, cpu, stages] in cost_table(costs, &skipped_ids) {
        let _ = writeln!(
            html,
            "<tr><td>{}</td><td class=\"v\">{wall}</td><td class=\"v\">{cpu}</td><td>{}</td></tr>",
            escape(&id),
            escape(&stages)
        );
    }
    html.push_str("</table>\n");
    for r in reports {
        let _ = writeln!(
            html,
            "<h2 id=\"{}\">{} (<code>{}</code>)</h2>",
            escape(&r.id),
            escape(&r.title),
            escape(&r.id)
        );
        for n in r.skipped.iter().chain(&r.notes) {
            let _ = writeln!(html, "<p>{}</p>", inline(n));
        }
        for fig in &r.figures {
            let lead = match thesis(&fig.thesis) {
                "" => String::new(),
                t => format!("<b>{}</b> — ", escape(t)),
            };
            let _ = writeln!(
                html,
                "<figure><img src=\"{}\" alt=\"{}\"><figcaption>{lead}{}</figcaption></figure>",
                escape(&fig.png),
                escape(alt(&fig.caption)),
                inline(&fig.caption)
            );
        }
        let files = outputs(root, &r.id);
        if !files.is_empty() {
            let links: Vec<String> = files
                .iter()
                .map(|(path, name)| format!("<a href=\"{}\">{}</a>", escape(path), escape(name)))
                .collect();
            let _ = writeln!(html, "<p>Outputs: {}</p>", links.join(", "));
        }
    }
    html.push_str("</body></html>\n");
    html
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::{Claim, FigureEntry, Verdict};

    /// Inline Markdown becomes HTML after escaping; an unpaired marker stays.
    #[test]
    fn inline_markdown_is_rendered() {
        assert_eq!(
            inline("see `a<b>.csv` and **this**"),
            "see <code>a&lt;b&gt;.csv</code> and <b>this</b>"
        );
        assert_eq!(inline("a ` alone"), "a ` alone");
        assert_eq!(inline("`x` and ` y"), "<code>x</code> and ` y");
    }

    /// A skipped experiment is listed as skipped with its notice, not costed as run; a
    /// figure without a thesis figure has no "—" lead; every output is linked.
    #[test]
    fn skipped_experiments_blank_thesis_cells_and_output_links() {
        let root = std::env::temp_dir().join(format!("dsgrid-report-{}", std::process::id()));
        std::fs::create_dir_all(root.join("a/sweep")).unwrap();
        std::fs::write(root.join("a/run.gif"), b"GIF89a").unwrap();
        let ran = ExperimentReport {
            id: "a".into(),
            title: "A".into(),
            figures: vec![FigureEntry {
                png: "a/f.png".into(),
                thesis: "—".into(),
                caption: "Speed: `tracking.csv`.".into(),
            }],
            claims: vec![Claim {
                claim: "c".into(),
                figure: "—".into(),
                measured: "m".into(),
                verdict: Verdict::NoDifferent,
                effects: Vec::new(),
            }],
            ..ExperimentReport::default()
        };
        let skipped = ExperimentReport {
            id: "b".into(),
            title: "B".into(),
            skipped: Some("Skipped: no captures.".into()),
            ..ExperimentReport::default()
        };
        let cost = |id: &str| Cost {
            id: id.into(),
            ..Cost::default()
        };
        write(&root, "T", "P", &[ran, skipped], &[cost("a"), cost("b")]).unwrap();
        let md = std::fs::read_to_string(root.join("report.md")).unwrap();
        let html = std::fs::read_to_string(root.join("report.html")).unwrap();
        assert!(
            md.contains("| c |  | m | **no different (within the margin)** |"),
            "{md}"
        );
        assert!(
            md.contains("## Skipped\n\n- `b`: Skipped: no captures."),
            "{md}"
        );
        assert!(
            md.contains("| b | 0.0 | 0.0 | skipped (no real captures) |"),
            "{md}"
        );
        assert!(!md.contains("**—**") && !html.contains("<b>—</b>"), "{md}");
        assert!(
            md.contains("Outputs: [run.gif](a/run.gif), [sweep/](a/sweep/)"),
            "{md}"
        );
        assert!(html.contains("<a href=\"a/run.gif\">run.gif</a>"), "{html}");
        assert!(
            html.contains("<figcaption>Speed: <code>tracking.csv</code>.</figcaption>"),
            "{html}"
        );
        assert!(
            html.contains("<li><code>b</code>: Skipped: no captures.</li>"),
            "{html}"
        );
        std::fs::remove_dir_all(&root).ok();
    }
}
