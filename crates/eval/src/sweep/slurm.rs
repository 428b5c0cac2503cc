//! `dsgrid sweep SWEEP.ron --emit slurm`: the batch script that runs a sweep as a Slurm
//! array job on a cluster and merges it when every task has finished.
//!
//! The script submits two jobs: the array (`sbatch --array=0-(T−1)`), task K running
//! `dsgrid sweep SWEEP --out DIR --shard K/T` — its share of the items, whole groups of
//! items that share one simulation ([`super::run::Shard`]) — and the merge, `dsgrid sweep
//! merge DIR`, held until the array has ended well (`--dependency=afterok`) and cancelled
//! by Slurm if a task fails (`--kill-on-invalid-dep=yes`), so nothing waits forever. DIR
//! must be on a filesystem every node sees. A failed task keeps the items it wrote;
//! `bash SCRIPT K,L` resubmits only the array indices given (each still shard K of T, since
//! T is written into the command, not read from the array) and a new merge. Logs are
//! `DIR/slurm/task_<array job>_<index>.out` and `merge_<job>.out`, so a resubmission
//! keeps the failed task's log. Paths are quoted for the shell at every level (a `$` in
//! DIR stays a `$`); `extra` sbatch arguments (`--time`, `--mem`, `--account`,
//! `--partition`) go to both jobs; `--parsable`'s `id;cluster` is cut to the id; and the
//! script stops before submitting when the array exceeds the cluster's `MaxArraySize`.

/// What the script needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Script<'a> {
    /// The sweep file, as the nodes will see it.
    pub sweep: &'a str,
    /// The output folder, on the shared filesystem.
    pub out: &'a str,
    /// The dsgrid program, as the nodes will see it.
    pub program: &'a str,
    /// Items in the sweep.
    pub items: usize,
    /// Items per array task.
    pub items_per_task: usize,
    /// CPUs per task.
    pub cpus: usize,
    /// Further sbatch arguments for both jobs (`--time=2:00:00`, `--account=lab`, …).
    pub extra: &'a [String],
}

/// `s` quoted for a POSIX shell.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

impl Script<'_> {
    /// Array tasks: ⌈items / items_per_task⌉.
    pub fn tasks(&self) -> usize {
        self.items.div_ceil(self.items_per_task.max(1)).max(1)
    }

    /// The submission script (bash): run it on the cluster's login node.
    pub fn text(&self) -> String {
        let tasks = self.tasks();
        let (program, sweep, out) = (quote(self.program), quote(self.sweep), quote(self.out));
        // Single-quoted whole, so the submitting shell expands nothing; the node's shell
        // expands $SLURM_ARRAY_TASK_ID.
        let task = quote(&format!(
            "{program} --threads {} sweep {sweep} --out {out} --shard \"$SLURM_ARRAY_TASK_ID\"/{tasks}",
            self.cpus
        ));
        let merge = quote(&format!("{program} sweep merge {out}"));
        let extra: String = self
            .extra
            .iter()
            .map(|a| format!(" {}", quote(a)))
            .collect();
        format!(
            r#"#!/bin/bash
# dsgrid sweep {sweep}: {items} items as a Slurm array of {tasks} tasks (about {per} items each,
# whole groups of items that share a simulation), merged into {out} when all have ended well.
#   bash THIS_SCRIPT          submit every task and the merge
#   bash THIS_SCRIPT 3,7      resubmit the array indices that failed (each reruns its own
#                             shard; the items it wrote are kept) and a new merge
# The output folder must be on a filesystem every node sees. A failed task cancels the
# merge (--kill-on-invalid-dep); its log stays in slurm/task_<job>_<index>.out.
set -euo pipefail
indices=${{1:-0-{last}}}
out={out}
max=$(scontrol show config 2> /dev/null | awk '$1 == "MaxArraySize" {{ print $3 }}' || true)
if [ -n "$max" ] && [ "$max" -le {last} ]; then
    echo "dsgrid sweep: {tasks} array tasks exceed this cluster's MaxArraySize ($max): emit the script again with a larger --items-per-task" >&2
    exit 1
fi
mkdir -p "$out"/{logs}
array=$(sbatch --parsable --job-name=dsgrid-sweep --array="$indices" \
    --cpus-per-task={cpus} --output="$out"/{logs}/task_%A_%a.out{extra} \
    --wrap={task})
array=${{array%%;*}}
merge=$(sbatch --parsable --job-name=dsgrid-sweep-merge --dependency=afterok:"$array" \
    --kill-on-invalid-dep=yes --output="$out"/{logs}/merge_%j.out{extra} \
    --wrap={merge})
merge=${{merge%%;*}}
echo "submitted array job $array (tasks $indices of {tasks}) and merge job $merge; results: $out/summary.csv"
"#,
            items = self.items,
            per = self.items.div_ceil(tasks),
            last = tasks - 1,
            cpus = self.cpus,
            logs = super::folder::LOGS,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn script(extra: &[String]) -> Script<'_> {
        Script {
            sweep: "sweeps/tracking.ron",
            out: "/shared/it's $HOME here",
            program: "/opt/dsgrid",
            items: 10,
            items_per_task: 3,
            cpus: 4,
            extra,
        }
    }

    /// Runs the script under bash with stand-ins for `sbatch` (records its arguments, one
    /// per line, answers `id;cluster`) and `scontrol` (reports `max` as MaxArraySize);
    /// returns the exit status and the recorded sbatch calls.
    fn submit(text: &str, args: &[&str], max: usize) -> (i32, Vec<Vec<String>>) {
        let dir = std::env::temp_dir().join(format!(
            "dsgrid-slurm-{}-{}-{max}",
            std::process::id(),
            args.join("_")
        ));
        std::fs::create_dir_all(&dir).unwrap();
        let log = dir.join("calls");
        let stub = |name: &str, body: &str| {
            let path = dir.join(name);
            std::fs::write(&path, format!("#!/bin/bash\n{body}\n")).unwrap();
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755)).unwrap();
        };
        stub(
            "sbatch",
            &format!(
                "for a in \"$@\"; do printf '%s\\n' \"$a\"; done >> '{}'; echo ---- >> '{}'; echo \"$((40 + $(grep -c -- ---- '{}')));cluster1\"",
                log.display(),
                log.display(),
                log.display()
            ),
        );
        stub(
            "scontrol",
            &format!("echo 'MaxArraySize            = {max}'"),
        );
        stub("mkdir", "true");
        std::fs::write(dir.join("submit.sh"), text).unwrap();
        let status = std::process::Command::new("bash")
            .arg(dir.join("submit.sh"))
            .args(args)
            .env("PATH", format!("{}:/usr/bin:/bin", dir.display()))
            .output()
            .unwrap();
        let calls = std::fs::read_to_string(&log).unwrap_or_default();
        std::fs::remove_dir_all(&dir).ok();
        let calls = calls
            .split("----\n")
            .filter(|c| !c.is_empty())
            .map(|c| c.lines().map(String::from).collect())
            .collect();
        (status.status.code().unwrap_or(-1), calls)
    }

    /// The array and its merge as sbatch receives them: the task's command with its shard
    /// K/T (K from the node's environment), nothing expanded on the login node, the merge
    /// cancelled if a task fails, logs by job and task, `id;cluster` cut to the id, the
    /// extra arguments on both jobs.
    #[test]
    fn the_script_submits_an_array_and_a_merge_that_cannot_hang() {
        let extra = ["--time=2:00:00".to_string(), "--account=my lab".to_string()];
        let s = script(&extra);
        assert_eq!(s.tasks(), 4);
        let (rc, calls) = submit(&s.text(), &[], 1001);
        assert_eq!(rc, 0);
        assert_eq!(calls.len(), 2, "{calls:?}");
        let (array, merge) = (&calls[0], &calls[1]);
        let has = |call: &[String], a: &str| call.iter().any(|x| x == a);
        assert!(has(array, "--array=0-3"), "{array:?}");
        assert!(has(array, "--cpus-per-task=4"));
        assert!(
            has(
                array,
                "--output=/shared/it's $HOME here/slurm/task_%A_%a.out"
            ),
            "{array:?}"
        );
        assert!(
            has(array, "--wrap='/opt/dsgrid' --threads 4 sweep 'sweeps/tracking.ron' --out '/shared/it'\\''s $HOME here' --shard \"$SLURM_ARRAY_TASK_ID\"/4"),
            "{array:?}"
        );
        // Slurm's answer `41;cluster1`: the merge depends on job 41.
        assert!(has(merge, "--dependency=afterok:41"), "{merge:?}");
        assert!(has(merge, "--kill-on-invalid-dep=yes"));
        assert!(has(
            merge,
            "--output=/shared/it's $HOME here/slurm/merge_%j.out"
        ));
        assert!(
            has(
                merge,
                "--wrap='/opt/dsgrid' sweep merge '/shared/it'\\''s $HOME here'"
            ),
            "{merge:?}"
        );
        for call in [array, merge] {
            assert!(
                has(call, "--time=2:00:00") && has(call, "--account=my lab"),
                "{call:?}"
            );
        }
    }

    /// Resubmitting the failed indices runs those array tasks (still shards of 4) and a new
    /// merge; an array larger than MaxArraySize submits nothing and says why.
    #[test]
    fn failed_tasks_are_resubmitted_by_index_and_the_array_fits_the_cluster() {
        let s = script(&[]);
        let (rc, calls) = submit(&s.text(), &["1,3"], 1001);
        assert_eq!(rc, 0);
        assert!(calls[0].iter().any(|a| a == "--array=1,3"), "{calls:?}");
        assert!(calls[0]
            .iter()
            .any(|a| a.ends_with("--shard \"$SLURM_ARRAY_TASK_ID\"/4")));
        assert_eq!(calls.len(), 2);
        let (rc, calls) = submit(&s.text(), &[], 4);
        assert_eq!(
            (rc, calls.len()),
            (0, 2),
            "MaxArraySize 4 allows indices 0-3"
        );
        let (rc, calls) = submit(&s.text(), &[], 3);
        assert_eq!((rc, calls.len()), (1, 0));
    }
}
