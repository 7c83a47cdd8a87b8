//! `neighbench compare A B`: two runs (`results.json`) or two bench reports side by side, per
//! solver and size, their median milliseconds and the ratio B / A. Times from two machines do
//! not compare: when the machines differ (CPU, cores or GPU adapter) the table says so and
//! compares each solver's speed relative to `cpu-grid` within its own file instead. Given a
//! noise threshold, each row gets a verdict and a regression beyond it fails the comparison.
//! What does not depend on the machine (pairs, node visits, dam fronts and heights, check
//! verdicts) is compared exactly, step by step where both files have the step.

use std::path::Path;

use crate::error::InputError;
use crate::results::{Machine, RunResults, SolverRun};

/// One row: a solver at one size in either file.
#[derive(Debug, Clone, PartialEq)]
pub struct ComparedRun {
    /// The solver's label.
    pub label: String,
    /// Particles.
    pub particles: usize,
    /// Median ms (per step, or per call of a bench report) in A, and relative to `cpu-grid` at
    /// that size in A.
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
    /// What differs between the two files in values no machine changes, one line each.
    pub machine_independent: Vec<String>,
    /// What one median times: "step" for runs, "call" for bench reports.
    pub timed: &'static str,
}

/// How one row's ratio reads against a noise threshold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// B slower than A by more than the threshold.
    Regression,
    /// B faster than A by more than the threshold.
    Improvement,
    /// Within the threshold.
    Unchanged,
}

impl Verdict {
    /// The verdict of `ratio` (B / A) against `threshold` (0.1 for 10 %).
    pub fn of(ratio: f64, threshold: f64) -> Self {
        if ratio > 1.0 + threshold {
            Verdict::Regression
        } else if ratio < 1.0 / (1.0 + threshold) {
            Verdict::Improvement
        } else {
            Verdict::Unchanged
        }
    }

    fn label(self) -> &'static str {
        match self {
            Verdict::Regression => "SLOWER",
            Verdict::Improvement => "faster",
            Verdict::Unchanged => "same",
        }
    }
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
                .find(|r| r.finder == crate::solvers::BASELINE && r.particles == run.particles)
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
        machine_independent: machine_independent_differences(a, b),
        timed: "step",
    }
}

/// The values of two runs that no machine changes, compared exactly at the steps both have:
/// what the configs simulate (scene but its sizes, SPH parameters, time step, seed,
/// obstacles), pairs, node visits, fronts and heights per record, and the check verdicts.
fn machine_independent_differences(a: &RunResults, b: &RunResults) -> Vec<String> {
    let mut differences = Vec::new();
    // What is simulated, beside the sizes and the steps (a run of fewer sizes or steps still
    // compares where both have them).
    let scene = |results: &RunResults| {
        let mut scene = results.config["scene"].clone();
        if let Some(fields) = scene.as_object_mut() {
            fields.remove("particles");
        }
        scene
    };
    let mut other: Vec<&str> = Vec::new();
    if scene(a) != scene(b) {
        other.push("scene");
    }
    for key in ["sph", "time_step", "seed", "obstacles"] {
        // A file written before a key was recorded says nothing of it.
        let (x, y) = (&a.config[key], &b.config[key]);
        if !x.is_null() && !y.is_null() && x != y {
            other.push(key);
        }
    }
    if !other.is_empty() {
        differences.push(format!(
            "the configs simulate other things: their {} differ",
            other.join(", ")
        ));
    }
    for run_a in &a.runs {
        let Some(run_b) = b
            .runs
            .iter()
            .find(|r| r.label == run_a.label && r.particles == run_a.particles)
        else {
            continue;
        };
        if let Some(line) = first_record_difference(run_a, run_b) {
            differences.push(format!(
                "{} ({} particles): {line}",
                run_a.label, run_a.particles
            ));
        }
        for check_a in &run_a.checks {
            if let Some(check_b) = run_b.checks.iter().find(|c| c.step == check_a.step)
                && (check_a.status != check_b.status
                    || check_a.missing != check_b.missing
                    || check_a.extra != check_b.extra)
            {
                differences.push(format!(
                    "{} ({} particles): the check at step {} is {} in A, {} in B",
                    run_a.label, run_a.particles, check_a.step, check_a.status, check_b.status
                ));
            }
        }
    }
    differences
}

/// The first record at which two runs of one solver and size differ in a machine-independent
/// value, described.
fn first_record_difference(a: &SolverRun, b: &SolverRun) -> Option<String> {
    for record_a in &a.records {
        let Some(record_b) = b.records.iter().find(|r| r.step == record_a.step) else {
            continue;
        };
        let fields = [
            (
                "pairs",
                record_a.pairs.map(|v| v as f64),
                record_b.pairs.map(|v| v as f64),
            ),
            (
                "max visits",
                record_a.visits.map(|v| v.max as f64),
                record_b.visits.map(|v| v.max as f64),
            ),
            ("front", record_a.front, record_b.front),
            ("height", record_a.height, record_b.height),
        ];
        for (name, value_a, value_b) in fields {
            if let (Some(x), Some(y)) = (value_a, value_b)
                && x.to_bits() != y.to_bits()
            {
                return Some(format!(
                    "{name} at step {} is {x} in A, {y} in B",
                    record_a.step
                ));
            }
        }
    }
    None
}

/// Two bench reports compared: per finder, the median ms and the ratio, and the pairs found
/// (which no machine changes) exactly.
pub fn compare_bench(a: &BenchSummary, b: &BenchSummary) -> Comparison {
    let mut runs = Vec::new();
    let mut machine_independent = Vec::new();
    let relative = |summary: &BenchSummary, median: f64| {
        summary
            .finders
            .iter()
            .find(|f| f.0 == crate::solvers::BASELINE)
            .filter(|_| median > 0.0)
            .map(|grid| grid.2 / median)
    };
    for (name, pairs, median) in &a.finders {
        let other = b.finders.iter().find(|f| &f.0 == name);
        if let Some((_, pairs_b, _)) = other
            && pairs_b != pairs
        {
            machine_independent.push(format!("{name}: {pairs} pairs in A, {pairs_b} in B"));
        }
        runs.push(ComparedRun {
            label: name.clone(),
            particles: a.particles,
            a: Some((*median, relative(a, *median))),
            b: other.map(|(_, _, m)| (*m, relative(b, *m))),
        });
    }
    for (name, _, median) in &b.finders {
        if !a.finders.iter().any(|f| &f.0 == name) {
            runs.push(ComparedRun {
                label: name.clone(),
                particles: b.particles,
                a: None,
                b: Some((*median, relative(b, *median))),
            });
        }
    }
    if a.particles != b.particles {
        machine_independent.push(format!(
            "the point sets differ: {} points in A, {} in B",
            a.particles, b.particles
        ));
    } else if let (Some(x), Some(y)) = (&a.points_sha256, &b.points_sha256)
        && x != y
    {
        // Same count, other points (or the same points in another id order).
        machine_independent.push(format!(
            "the point sets differ: {} points each, sha256 {} in A, {} in B",
            a.particles,
            &x[..x.len().min(12)],
            &y[..y.len().min(12)]
        ));
    }
    if a.radius != b.radius {
        let shown = |radius: Option<f64>| radius.map_or("none".to_string(), |r| r.to_string());
        machine_independent.push(format!(
            "the radii differ: {} in A, {} in B",
            shown(a.radius),
            shown(b.radius)
        ));
    }
    Comparison {
        same_machine: a.machine == b.machine,
        machine_a: a.machine.clone(),
        machine_b: b.machine.clone(),
        runs,
        machine_independent,
        timed: "call",
    }
}

/// What `compare` reads of a bench report (`neighbench bench --report`).
#[derive(Debug, Clone, PartialEq)]
pub struct BenchSummary {
    /// Points.
    pub particles: usize,
    /// The radius searched (`None` in a report that lacks it).
    pub radius: Option<f64>,
    /// The sha256 of the points file, from the report's provenance (`None` where it has none).
    pub points_sha256: Option<String>,
    /// The machine, one line.
    pub machine: String,
    /// Each finder's name, pairs found and median ms.
    pub finders: Vec<(String, u64, f64)>,
}

/// Either kind of file `compare` reads.
pub enum Compared {
    /// A `results.json` of `neighbench run`.
    Run(Box<RunResults>),
    /// A report of `neighbench bench --report`.
    Bench(BenchSummary),
}

impl Compared {
    /// Reads `path` as a results file or a bench report, whichever it is.
    pub fn load(path: &Path) -> Result<Self, InputError> {
        let source = path.display().to_string();
        let value: serde_json::Value = crate::io::read_json_file(path)?;
        if value.get("runs").is_some() {
            return Ok(Compared::Run(Box::new(RunResults::load(path)?)));
        }
        let not_ours = || {
            InputError::new(
                &source,
                "",
                "is neither a results.json of `neighbench run` nor a `neighbench bench` report",
            )
        };
        if crate::results::ReportKind::of(&value) == Some(crate::results::ReportKind::Check) {
            return Err(InputError::new(
                &source,
                "",
                "is a `neighbench check` report, which holds verdicts, not times: compare takes two results.json files or two bench reports",
            ));
        }
        let finders = value
            .get("finders")
            .and_then(|f| f.as_array())
            .filter(|_| value.get("machine").is_some())
            .ok_or_else(not_ours)?;
        let machine: Machine = serde_json::from_value(value["machine"].clone())
            .map_err(|e| InputError::new(&source, "machine", e.to_string()))?;
        let finders = finders
            .iter()
            .enumerate()
            .map(|(k, f)| {
                let field = |name: &str| {
                    f.get(name).ok_or_else(|| {
                        InputError::new(&source, format!("finders[{k}].{name}"), "is missing")
                    })
                };
                Ok((
                    field("name")?.as_str().unwrap_or_default().to_string(),
                    field("pairs")?.as_u64().unwrap_or_default(),
                    field("median_ms")?.as_f64().unwrap_or_default(),
                ))
            })
            .collect::<Result<_, InputError>>()?;
        let points_sha256 = value["provenance"]["inputs"]
            .as_array()
            .and_then(|inputs| inputs.iter().find(|input| input["role"] == "points"))
            .and_then(|input| input["sha256"].as_str())
            .map(str::to_string);
        Ok(Compared::Bench(BenchSummary {
            particles: value["particles"].as_u64().unwrap_or_default() as usize,
            radius: value["radius"].as_f64(),
            points_sha256,
            machine: machine_line(&machine),
            finders,
        }))
    }
}

/// Compares two files of the same kind; a run with a bench report is refused.
pub fn compare_files(a: &Compared, b: &Compared) -> Result<Comparison, InputError> {
    match (a, b) {
        (Compared::Run(a), Compared::Run(b)) => Ok(compare(a, b)),
        (Compared::Bench(a), Compared::Bench(b)) => Ok(compare_bench(a, b)),
        _ => Err(InputError::new(
            "compare",
            "",
            "A and B must be of one kind: two results.json files or two bench reports",
        )),
    }
}

impl Comparison {
    /// The rows whose ratio is a regression beyond `threshold`, as lines.
    pub fn regressions(&self, threshold: f64) -> Vec<String> {
        self.runs
            .iter()
            .filter_map(|run| {
                let ratio = self.ratio(run)?;
                (Verdict::of(ratio, threshold) == Verdict::Regression).then(|| {
                    format!(
                        "{} ({} particles): {:.2}× A's time",
                        run.label, run.particles, ratio
                    )
                })
            })
            .collect()
    }

    /// B / A for `run`: of median times on one machine, of speed-ups over cpu-grid across two
    /// (where a higher speed-up is faster, so its inverse).
    fn ratio(&self, run: &ComparedRun) -> Option<f64> {
        match (run.a, run.b) {
            (Some((a, _)), Some((b, _))) if self.same_machine && a > 0.0 => Some(b / a),
            (Some((_, Some(a))), Some((_, Some(b)))) if !self.same_machine && b > 0.0 => {
                Some(a / b)
            }
            _ => None,
        }
    }

    /// The table `neighbench compare` prints, with a verdict column when `threshold` is given.
    pub fn table_with(&self, threshold: Option<f64>) -> String {
        let mut out = self.table();
        if let Some(threshold) = threshold {
            out.push_str(&format!(
                "verdicts at a noise threshold of {:.0} % (time B / A; across machines, from the speed-ups over cpu-grid):\n",
                threshold * 100.0
            ));
            for run in &self.runs {
                if let Some(ratio) = self.ratio(run) {
                    out.push_str(&format!(
                        "  {:<44} {:>10} {:>8.2} {}\n",
                        run.label,
                        run.particles,
                        ratio,
                        Verdict::of(ratio, threshold).label()
                    ));
                }
            }
        }
        if self.machine_independent.is_empty() {
            out.push_str("machine-independent values (pairs, visits, fronts, checks): identical where both have them\n");
        } else {
            out.push_str("machine-independent values DIFFER:\n");
            for line in &self.machine_independent {
                out.push_str(&format!("  {line}\n"));
            }
        }
        out
    }

    /// The table `neighbench compare` prints.
    pub fn table(&self) -> String {
        let mut out = if self.same_machine {
            format!(
                "same machine: {}\ncomparing median ms per {}; ratio = B / A (below 1: B is faster)\n",
                self.machine_a, self.timed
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
