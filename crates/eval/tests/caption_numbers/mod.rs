//! Every result a figure's caption states is a number of that experiment's CSVs: each number
//! of three or more significant digits in a caption (a measured value; the small numbers of a
//! setup — "1 s", "5 m/s" — and thesis references such as "Fig. 4.11" are left out) must
//! equal, at the caption's decimals, a number in one of the CSVs of the experiment's folder,
//! or that number in per cent (a share quoted as a percentage).

use std::path::Path;

use dsgrid_eval::output::ExperimentReport;

/// A number in a caption: its value and how many decimals it was printed with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quoted {
    pub value: f64,
    pub decimals: i32,
    pub significant: usize,
}

/// The numbers of `text` (a `−` or `-` sign, thousands separated by `,` when three digits
/// follow), without thesis references (`Fig. 4.3`, `§5.4`, `Eq. 3.16`, `App. B`) and without
/// digits inside names (`fig4_3`, `x2`, `3D`).
pub fn quoted(text: &str) -> Vec<Quoted> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        if !chars[i].is_ascii_digit() {
            i += 1;
            continue;
        }
        let start = i;
        let mut digits = String::new();
        while i < chars.len() {
            let c = chars[i];
            if c.is_ascii_digit() {
                digits.push(c);
                i += 1;
            } else if c == ','
                && chars[i + 1..]
                    .iter()
                    .take(3)
                    .filter(|d| d.is_ascii_digit())
                    .count()
                    == 3
                && chars.get(i + 4).is_none_or(|d| !d.is_ascii_digit())
                && !digits.contains('.')
            {
                i += 1;
            } else if c == '.'
                && !digits.contains('.')
                && chars.get(i + 1).is_some_and(|d| d.is_ascii_digit())
            {
                digits.push('.');
                i += 1;
            } else {
                break;
            }
        }
        let before: String = chars[..start]
            .iter()
            .rev()
            .take(6)
            .collect::<String>()
            .chars()
            .rev()
            .collect();
        let in_name = start > 0 && (chars[start - 1].is_alphanumeric() || chars[start - 1] == '_');
        let reference = ["Fig. ", "Figs. ", "§", "Eq. ", "Eqs. ", "ch. ", "Table "]
            .iter()
            .any(|r| before.ends_with(r));
        // "3D", "2nd": a digit run glued to letters is a name, not a value.
        let glued = chars.get(i).is_some_and(|c| c.is_ascii_alphabetic());
        if in_name || reference || glued {
            continue;
        }
        let negative = start > 0 && (chars[start - 1] == '−' || chars[start - 1] == '-');
        let Ok(v) = digits.parse::<f64>() else {
            continue;
        };
        let decimals = digits.split_once('.').map_or(0, |(_, d)| d.len() as i32);
        let significant = digits
            .chars()
            .filter(|c| c.is_ascii_digit())
            .skip_while(|c| *c == '0')
            .count();
        out.push(Quoted {
            value: if negative { -v } else { v },
            decimals,
            significant,
        });
    }
    out
}

/// Every number of every CSV under `dir` (recursively).
pub fn csv_numbers(dir: &Path) -> Vec<f64> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return out;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(csv_numbers(&p));
        } else if p.extension().is_some_and(|x| x == "csv") {
            let text = std::fs::read_to_string(&p).unwrap_or_default();
            out.extend(
                text.split([',', '\n', ';', ' ', '"'])
                    .filter_map(|c| c.trim().parse::<f64>().ok())
                    .filter(|v| v.is_finite()),
            );
        }
    }
    out
}

/// Whether `q` is one of `numbers` (or one of them in per cent) at its decimals: within half
/// a unit of its last digit (and of the CSV's own rounding).
pub fn found(q: &Quoted, numbers: &[f64]) -> bool {
    let unit = 10f64.powi(-q.decimals);
    numbers.iter().any(|&c| {
        [c, 100.0 * c].iter().any(|&v| {
            // The CSV's value is itself rounded; allow its last digit too.
            let slack = 0.5 * unit + 1e-9 * v.abs().max(1.0) + 0.5e-4;
            (v - q.value).abs() <= slack
        })
    })
}

/// The caption check over a quick run's reports: the numbers of every figure's caption that
/// are not in its experiment's CSVs, per figure.
pub fn check(root: &Path, reports: &[ExperimentReport]) {
    let mut missing = Vec::new();
    let mut checked = 0;
    for r in reports {
        let numbers = csv_numbers(&root.join(&r.id));
        for fig in &r.figures {
            for q in quoted(&fig.caption)
                .into_iter()
                .filter(|q| q.significant >= 3)
            {
                checked += 1;
                if !found(&q, &numbers) {
                    missing.push(format!("{}: {} in «{}»", fig.png, q.value, fig.caption));
                }
            }
        }
    }
    assert!(checked >= 40, "only {checked} numbers in captions");
    assert!(
        missing.is_empty(),
        "numbers in captions that no CSV of the experiment holds:\n{}",
        missing.join("\n")
    );
}

#[test]
fn numbers_are_read_as_printed() {
    let q = quoted(
        "At 1,234.5 m (Fig. 4.11, §5.4) the 3D map fig4_3 has −0.27 s and 12.0 %, 2 of 100.",
    );
    let values: Vec<(f64, i32)> = q.iter().map(|q| (q.value, q.decimals)).collect();
    assert_eq!(
        values,
        vec![(1234.5, 1), (-0.27, 2), (12.0, 1), (2.0, 0), (100.0, 0)]
    );
    assert_eq!(q[0].significant, 5);
    assert_eq!(q[1].significant, 2);
    // A list is not a thousands separator.
    let q = quoted("N = 500, 1500, 3000");
    assert_eq!(
        q.iter().map(|q| q.value).collect::<Vec<_>>(),
        vec![500.0, 1500.0, 3000.0]
    );
    let csv = [0.0123, 7837.04, 1.2];
    assert!(found(&quoted("1.23 %")[0], &csv));
    assert!(found(&quoted("7837.0")[0], &csv));
    assert!(!found(&quoted("7837.2")[0], &csv));
    assert!(!found(&quoted("1.25")[0], &csv));
}
