//! `dsgrid sweep SWEEP.ron --emit slurm`: the batch script that runs a sweep as a Slurm
//! array job on a cluster and merges it when every task has finished.
//!
//! The script submits two jobs: the array (`sbatch --array=0-(T−1)`), each task running
//! `dsgrid sweep SWEEP --out DIR --shard-from-env`, so task K of T runs the items with
//! index mod T = K; and the merge, `dsgrid sweep merge DIR`, held until the array has ended
//! well (`--dependency=afterok`). DIR must be on a filesystem every node sees; a task that
//! fails or is requeued keeps the items it wrote, so resubmitting the script finishes the
//! sweep.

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
        let (sweep, out, program) = (quote(self.sweep), quote(self.out), quote(self.program));
        let tasks = self.tasks();
        format!(
            r#"#!/bin/bash
# dsgrid sweep {sweep}: {items} items as a Slurm array of {tasks} tasks (about {per} items each),
# merged into {out} when all have ended well. Submit with: bash THIS_SCRIPT
# The output folder must be on a filesystem every node sees. Resubmitting after a failure
# runs only the items still missing.
set -euo pipefail
mkdir -p {out}/{logs}
array=$(sbatch --parsable --job-name=dsgrid-sweep --array=0-{last} \
    --cpus-per-task={cpus} --output={out}/{logs}/task_%a.out \
    --wrap="{program} --threads {cpus} sweep {sweep} --out {out} --shard-from-env")
merge=$(sbatch --parsable --job-name=dsgrid-sweep-merge --dependency=afterok:"$array" \
    --output={out}/{logs}/merge.out \
    --wrap="{program} sweep merge {out}")
echo "submitted array job $array ({tasks} tasks) and merge job $merge; results: {out}/summary.csv"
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

    #[test]
    fn the_script_submits_an_array_and_a_dependent_merge() {
        let s = Script {
            sweep: "sweeps/tracking.ron",
            out: "/shared/it's here",
            program: "dsgrid",
            items: 10,
            items_per_task: 3,
            cpus: 4,
        };
        assert_eq!(s.tasks(), 4);
        let t = s.text();
        assert!(t.contains("--array=0-3"), "{t}");
        assert!(t.contains("--shard-from-env"));
        assert!(t.contains("--dependency=afterok:\"$array\""));
        assert!(t.contains("sweep merge '/shared/it'\\''s here'"), "{t}");
        assert!(t.contains("--cpus-per-task=4"));
    }
}
