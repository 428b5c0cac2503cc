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
fn cost_table(costs: &[Cost]) -> Vec<[String; 4]> {
    let mut rows: Vec<[String; 4]> = costs
        .iter()
        .map(|c| {
            [
                c.id.clone(),
                format!("{:.1}", c.wall_s),
                format!("{:.1}", c.cpu_s),
                crate::cost::stages_summary(c),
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

/// Writes `root/report.md`, `root/report.html` and `root/cost.csv` (what each experiment
/// cost, [`crate::cost`]; its rows also in the headline table).
pub fn write(
    root: &Path,
    title: &str,
    preface: &str,
    reports: &[ExperimentReport],
    costs: &[Cost],
) -> Result<(), EvalError> {
    let cost_of = |id: &str| costs.iter().find(|c| c.id == id).map(cost_rows);
    let mut md = format!("# {title}\n\n{preface}\n\n## The thesis's claims\n\n| claim | thesis | measured in this run | verdict | section |\n|---|---|---|---|---|\n");
    for r in reports {
        for c in &r.claims {
            let _ = writeln!(
                md,
                "| {} | {} | {} | **{}** | [{}](#{}) |",
                c.claim,
                c.figure,
                c.measured,
                c.verdict.as_str(),
                r.id,
                r.id
            );
        }
    }
    md.push_str("\n## Headline numbers\n\n| experiment | quantity | value |\n|---|---|---:|\n");
    for r in reports {
        for (q, v) in r.headline.iter().chain(&cost_of(&r.id).unwrap_or_default()) {
            let _ = writeln!(md, "| {} | {} | {} |", r.id, q, v);
        }
    }
    md.push_str("\n## What each experiment cost\n\n| experiment | wall, s | CPU, s | stages: CPU, s |\n|---|---:|---:|---|\n");
    for [id, wall, cpu, stages] in cost_table(costs) {
        let _ = writeln!(md, "| {id} | {wall} | {cpu} | {stages} |");
    }
    for r in reports {
        let _ = write!(
            md,
            "\n<a id=\"{}\"></a>\n\n## {} (`{}`)\n\n",
            r.id, r.title, r.id
        );
        for n in &r.notes {
            let _ = writeln!(md, "{n}\n");
        }
        for fig in &r.figures {
            let _ = write!(
                md,
                "**{}** — {}\n\n![{}]({})\n\n",
                fig.thesis, fig.caption, fig.thesis, fig.png
            );
        }
    }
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
                escape(&c.claim),
                escape(&c.figure),
                escape(&c.measured),
                c.verdict.as_str(),
                escape(&r.id),
                escape(&r.id)
            );
        }
    }
    html.push_str("</table>\n<h2>Headline numbers</h2>\n<table><tr><th>experiment</th><th>quantity</th><th>value</th></tr>\n");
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
    for [id, wall, cpu, stages] in cost_table(costs) {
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
        for n in &r.notes {
            let _ = writeln!(html, "<p>{}</p>", escape(n));
        }
        for fig in &r.figures {
            let _ = writeln!(
                html,
                "<figure><img src=\"{}\" alt=\"{}\"><figcaption><b>{}</b> — {}</figcaption></figure>",
                escape(&fig.png),
                escape(&fig.thesis),
                escape(&fig.thesis),
                escape(&fig.caption)
            );
        }
    }
    html.push_str("</body></html>\n");
    write_atomic(&root.join("report.md"), md.as_bytes())?;
    write_atomic(&root.join("report.html"), html.as_bytes())?;
    write_atomic(&root.join("cost.csv"), crate::cost::csv(costs).as_bytes())?;
    Ok(())
}
