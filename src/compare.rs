//! `neighbench compare A/results.json B/results.json`: two runs side by side, per solver and
//! size, their median milliseconds per step and the ratio B / A. Times from two machines do
//! not compare: when the machines differ (CPU, cores or GPU adapter) the table says so and
//! compares each solver's speed relative to `cpu-grid` within its own file instead.

use crate::results::{Machine, RunResults};

/// One row: a solver at one size in either file.
#[derive(Debug, Clone, PartialEq)]
pub struct ComparedRun {
    /// The solver's label.
    pub label: String,
    /// Particles.
    pub particles: usize,
    /// Median ms per step in A, and relative to `cpu-grid` at that size in A.
    pub a: Option<(f64, Option<f64>)>,
    /// The same in B.
    pub b: Option<(f64, Option<f64>)>,
}

/// Two results files compared.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// True when both ran on the same machine (CPU model, cores, adapter).
    pub same_machine: bool,
    /// A's machine, one line.
    pub machine_a: String,
    /// B's machine, one line.
    pub machine_b: String,
    /// Every solver and size of either file, in A's order, then B's extras.
    pub runs: Vec<ComparedRun>,
}

fn machine_line(machine: &Machine) -> String {
    format!(
        "{} ({} cores), GPU {}",
        machine.cpu_model,
        machine.cores,
        machine.adapter.as_deref().unwrap_or("none")
    )
}

/// The median ms and the speed relative to `cpu-grid` of each completed run of `results`.
fn medians(results: &RunResults) -> Vec<(String, usize, f64, Option<f64>)> {
    results
        .runs
        .iter()
        .filter_map(|run| {
            let median = run
                .summary
                .median_ms
                .filter(|_| run.status == "completed")?;
            let grid = results
                .runs
                .iter()
                .find(|r| r.finder == "cpu-grid" && r.particles == run.particles)
                .and_then(|r| r.summary.median_ms);
            // Speed-up over the grid: how many grid steps one step of this solver is worth.
            let relative = grid.filter(|_| median > 0.0).map(|g| g / median);
            Some((run.label.clone(), run.particles, median, relative))
        })
        .collect()
}

/// Compares `a` with `b`.
pub fn compare(a: &RunResults, b: &RunResults) -> Comparison {
    let (in_a, in_b) = (medians(a), medians(b));
    let mut runs: Vec<ComparedRun> = Vec::new();
    for (label, particles, median, relative) in &in_a {
        runs.push(ComparedRun {
            label: label.clone(),
            particles: *particles,
            a: Some((*median, *relative)),
            b: in_b
                .iter()
                .find(|(l, p, ..)| l == label && p == particles)
                .map(|(_, _, m, r)| (*m, *r)),
        });
    }
    for (label, particles, median, relative) in &in_b {
        if !runs
            .iter()
            .any(|r| &r.label == label && r.particles == *particles)
        {
            runs.push(ComparedRun {
                label: label.clone(),
                particles: *particles,
                a: None,
                b: Some((*median, *relative)),
            });
        }
    }
    let same = |m: &Machine, n: &Machine| {
        m.cpu_model == n.cpu_model && m.cores == n.cores && m.adapter == n.adapter
    };
    Comparison {
        same_machine: same(&a.machine, &b.machine),
        machine_a: machine_line(&a.machine),
        machine_b: machine_line(&b.machine),
        runs,
    }
}

impl Comparison {
    /// The table `neighbench compare` prints.
    pub fn table(&self) -> String {
        let mut out = if self.same_machine {
            format!(
                "same machine: {}\ncomparing median ms per step; ratio = B / A (below 1: B is faster)\n",
                self.machine_a
            )
        } else {
            format!(
                "different machines: times do not compare across them\n  A: {}\n  B: {}\ncomparing each solver's speed-up over cpu-grid within its own file; ratio = B / A\n",
                self.machine_a, self.machine_b
            )
        };
        let show = |value: Option<f64>, digits: usize| {
            value.map_or("-".to_string(), |v| format!("{v:.digits$}"))
        };
        out.push_str(&format!(
            "{:<44} {:>10} {:>12} {:>12} {:>8}\n",
            "solver",
            "particles",
            if self.same_machine {
                "A ms"
            } else {
                "A vs grid"
            },
            if self.same_machine {
                "B ms"
            } else {
                "B vs grid"
            },
            "ratio"
        ));
        for run in &self.runs {
            let pick = |side: Option<(f64, Option<f64>)>| {
                side.and_then(|(ms, relative)| {
                    if self.same_machine {
                        Some(ms)
                    } else {
                        relative
                    }
                })
            };
            let (a, b) = (pick(run.a), pick(run.b));
            let ratio = match (a, b) {
                (Some(a), Some(b)) if a > 0.0 => Some(b / a),
                _ => None,
            };
            out.push_str(&format!(
                "{:<44} {:>10} {:>12} {:>12} {:>8}\n",
                run.label,
                run.particles,
                show(a, 3),
                show(b, 3),
                show(ratio, 2)
            ));
        }
        out
    }
}
