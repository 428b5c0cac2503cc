//! Resource budgets: what a run will allocate or write is estimated before the work starts,
//! and refused over the budget with the input that drives it and what it would need.
//!
//! | budget | default | CLI flag |
//! |---|---|---|
//! | memory of one run's largest structures | half the machine's RAM (`/proc/meminfo`; 8 GiB where unknown) | `--max-memory` |
//! | bytes a run writes | 50 GiB | `--max-output` |
//! | bytes of one input file | 256 MiB | `--max-input` |
//! | worker threads | 4 × the cores | `--threads` (refused above the cap) |
//!
//! The budgets are process-wide: the program sets them once ([`set`]) from its flags, the
//! libraries read them ([`get`]) where they size an allocation.

use std::fmt;
use std::sync::OnceLock;

/// Default output budget, bytes (50 GiB).
pub const DEFAULT_OUTPUT: u64 = 50 << 30;
/// Default cap on one input file, bytes (256 MiB: a scenario or config is kilobytes, a
/// VLP-16 point cloud about a megabyte).
pub const DEFAULT_INPUT: u64 = 256 << 20;
/// Memory budget where the machine's RAM is unknown, bytes (8 GiB).
pub const FALLBACK_MEMORY: u64 = 8 << 30;
/// The thread cap as a multiple of the cores.
pub const THREADS_PER_CORE: usize = 4;

/// The budgets of this process.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Budget {
    /// Bytes the largest structures of one run may take.
    pub memory: u64,
    /// Bytes one run may write.
    pub output: u64,
    /// Bytes of one input file (scenario, config, point cloud).
    pub input: u64,
}

impl Default for Budget {
    fn default() -> Self {
        Budget {
            memory: default_memory(),
            output: DEFAULT_OUTPUT,
            input: DEFAULT_INPUT,
        }
    }
}

static BUDGET: OnceLock<Budget> = OnceLock::new();

/// Sets this process's budgets (once; a second call is ignored and returns false).
pub fn set(b: Budget) -> bool {
    BUDGET.set(b).is_ok()
}

/// This process's budgets ([`Budget::default`] unless [`set`]).
pub fn get() -> Budget {
    *BUDGET.get_or_init(Budget::default)
}

/// Half of `MemTotal` in `/proc/meminfo`, or [`FALLBACK_MEMORY`].
pub fn default_memory() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| {
            let line = t.lines().find(|l| l.starts_with("MemTotal:"))?;
            let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
            Some(kib * 1024 / 2)
        })
        .unwrap_or(FALLBACK_MEMORY)
}

/// The most worker threads accepted: [`THREADS_PER_CORE`] × the cores.
pub fn max_threads() -> usize {
    THREADS_PER_CORE * std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Which budget an estimate exceeded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OverBudget {
    /// What would be allocated or written, e.g. "the mapping grids".
    pub what: String,
    /// The input that drives the cost, e.g. "grid.resolution = 0.001 on a 120 m × 80 m scene".
    pub driver: String,
    /// Bytes needed.
    pub needed: u64,
    /// The budget, bytes.
    pub budget: u64,
    /// The flag that raises it.
    pub flag: &'static str,
}

impl fmt::Display for OverBudget {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} would need {} ({}), over the budget of {}; change the input or raise {}",
            self.what,
            crate::num::bytes(self.needed),
            self.driver,
            crate::num::bytes(self.budget),
            self.flag
        )
    }
}

impl std::error::Error for OverBudget {}

/// Ok when `needed` fits `budget`, else the [`OverBudget`] that `flag` raises.
fn fits(
    what: &str,
    driver: &str,
    needed: u64,
    budget: u64,
    flag: &'static str,
) -> Result<(), OverBudget> {
    if needed <= budget {
        return Ok(());
    }
    Err(OverBudget {
        what: what.into(),
        driver: driver.into(),
        needed,
        budget,
        flag,
    })
}

/// Ok when `needed` bytes of memory fit the budget.
pub fn memory(what: &str, driver: &str, needed: u64) -> Result<(), OverBudget> {
    fits(what, driver, needed, get().memory, "--max-memory")
}

/// Ok when `needed` bytes of output fit the budget.
pub fn output(what: &str, driver: &str, needed: u64) -> Result<(), OverBudget> {
    fits(what, driver, needed, get().output, "--max-output")
}

/// `a × b × c` bytes, saturating (estimates of absurd inputs must not overflow).
pub fn product(factors: &[f64]) -> u64 {
    let p = factors.iter().product::<f64>();
    if p.is_finite() && p < u64::MAX as f64 {
        p.max(0.0) as u64
    } else {
        u64::MAX
    }
}

/// A size with a unit suffix (`512M`, `4G`, `1T`, or bytes), as the flags take it.
pub fn parse_size(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let (num, mult) = match t.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => {
            let m: u64 = match c.to_ascii_uppercase() {
                'K' => 1 << 10,
                'M' => 1 << 20,
                'G' => 1 << 30,
                'T' => 1 << 40,
                _ => return Err(format!("expected a size such as 512M or 4G, found {s:?}")),
            };
            (&t[..i], m)
        }
        _ => (t, 1),
    };
    let v: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("expected a size such as 512M or 4G, found {s:?}"))?;
    if !(v.is_finite() && v > 0.0) {
        return Err(format!("expected a size > 0, found {s:?}"));
    }
    Ok(product(&[v, mult as f64]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_estimates_saturate() {
        assert_eq!(parse_size("4G"), Ok(4 << 30));
        assert_eq!(parse_size("512m"), Ok(512 << 20));
        assert_eq!(parse_size("1.5K"), Ok(1536));
        assert_eq!(parse_size("1000"), Ok(1000));
        assert!(parse_size("0").is_err() && parse_size("4X").is_err() && parse_size("G").is_err());
        assert_eq!(product(&[1e300, 1e300]), u64::MAX);
        assert_eq!(product(&[2.0, 3.0, 4.0]), 24);
        assert!(default_memory() > 0 && max_threads() >= THREADS_PER_CORE);
    }

    #[test]
    fn over_budget_names_what_drives_it() {
        let e = OverBudget {
            what: "the tracking grid".into(),
            driver: "grid_size = (2000, 2000) at 0.1 m".into(),
            needed: 5 << 30,
            budget: 4 << 30,
            flag: "--max-memory",
        }
        .to_string();
        assert_eq!(
            e,
            "the tracking grid would need 5.0 GiB (grid_size = (2000, 2000) at 0.1 m), over the budget of 4.0 GiB; change the input or raise --max-memory"
        );
    }
}
