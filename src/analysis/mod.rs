//! The analysis of a run, below the commands that print and draw it: medians and the summary
//! of a case's steps, the dam's front and column height, the Martin & Moyce (1952) agreement
//! of a dam break, and the summary table. `harness` records through it, `plot` draws from it
//! and `main` prints it; none of them computes these on its own.

use crate::results::{RunResults, StepRecord, Summary};
use crate::solvers::Phases;
use crate::sph::ParticleState;
pub use crate::timing::{median, quantile};

/// Martin & Moyce (1952), n² = 2: (series, non-dimensional time, value).
const MARTIN_MOYCE: &str = include_str!("martin-moyce-1952-n2-2.csv");

/// Medians over the timed (non-warm-up) steps.
pub fn summarise(records: &[StepRecord]) -> Summary {
    let timed: Vec<&StepRecord> = records.iter().filter(|r| !r.warmup).collect();
    let mut phases = std::collections::BTreeMap::new();
    type PhaseField = fn(&Phases) -> Option<f64>;
    let pick: [(&str, PhaseField); 7] = [
        ("collide", |p| p.collide),
        ("build", |p| p.build),
        ("search", |p| p.search),
        ("sph", |p| p.sph),
        ("integrate", |p| p.integrate),
        ("reorder", |p| p.reorder),
        ("reorder_device", |p| p.reorder_device),
    ];
    for (name, field) in pick {
        if let Some(value) = median(timed.iter().filter_map(|r| field(&r.phases_ms)).collect()) {
            phases.insert(name.to_string(), value);
        }
    }
    Summary {
        steps_timed: timed.len(),
        median_ms: median(timed.iter().map(|r| r.phases_ms.total).collect()),
        median_phases_ms: phases,
        max_visits: records.iter().filter_map(|r| r.visits.map(|v| v.max)).max(),
    }
}

/// The first quartile, median and third quartile of one phase over a run's timed steps (the
/// steps [`summarise`] takes its median from), where any step has it: the spread a figure
/// draws around the median.
pub fn phase_quartiles(
    records: &[StepRecord],
    phase: impl Fn(&Phases) -> Option<f64>,
) -> Option<[f64; 3]> {
    let mut values: Vec<f64> = records
        .iter()
        .filter(|r| !r.warmup)
        .filter_map(|r| phase(&r.phases_ms))
        .collect();
    values.sort_by(f64::total_cmp);
    Some([
        quantile(&values, 0.25)?,
        quantile(&values, 0.5)?,
        quantile(&values, 0.75)?,
    ])
}

/// The dam's surge front (largest x) and the residual column height at the wall (largest y
/// among particles within `h` of the wall at x = 0), in metres.
pub fn dam_front_and_height(state: &ParticleState, support_radius: f32) -> (f64, f64) {
    let front = state.positions.iter().map(|p| p[0]).fold(0.0f32, f32::max);
    let height = state
        .positions
        .iter()
        .filter(|p| p[0] <= support_radius)
        .map(|p| p[1])
        .fold(0.0f32, f32::max);
    (front as f64, height as f64)
}

/// Martin & Moyce's points of one series (`front` or `height`).
pub fn martin_moyce(series: &str) -> Vec<(f64, f64)> {
    MARTIN_MOYCE
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .filter_map(|line| {
            let fields: Vec<&str> = line.split(',').collect();
            (fields.len() == 3 && fields[0] == series)
                .then(|| Some((fields[1].parse().ok()?, fields[2].parse().ok()?)))
                .flatten()
        })
        .collect()
}

/// How a dam-break run compares with Martin & Moyce (1952), the figures issue 14 aims at.
#[derive(Debug, Clone, PartialEq)]
pub struct DamAgreement {
    /// The run.
    pub label: String,
    /// Particles.
    pub particles: usize,
    /// Largest relative error of the surge front Z at the measured points with T in [1, 3].
    pub front: Option<f64>,
    /// Largest relative error of the column height H at the measured points with τ <= 3.
    pub height: Option<f64>,
    /// Mean density error `|ρ − ρ0| / ρ0`, median over the last quarter of the records.
    pub density: Option<f64>,
}

/// Linear interpolation of `curve` (ascending in x) at `x`, inside its range.
fn interpolate(curve: &[(f64, f64)], x: f64) -> Option<f64> {
    let k = curve.windows(2).position(|w| w[0].0 <= x && x <= w[1].0)?;
    let ((x0, y0), (x1, y1)) = (curve[k], curve[k + 1]);
    Some(if x1 > x0 {
        y0 + (y1 - y0) * (x - x0) / (x1 - x0)
    } else {
        y0
    })
}

/// The agreement of every completed dam-break run of `results` with Martin & Moyce.
pub fn martin_moyce_agreement(results: &RunResults) -> Vec<DamAgreement> {
    let g = gravity(results);
    results
        .runs
        .iter()
        .filter(|r| r.status == "completed")
        .filter_map(|run| {
            let a = run.column_width? as f64;
            let curve =
                |value: fn(&crate::results::StepRecord) -> Option<f64>, time: f64, size: f64| {
                    run.records
                        .iter()
                        .filter_map(|s| value(s).map(|v| (s.time * time, v / size)))
                        .collect::<Vec<_>>()
                };
            let front = curve(|s| s.front, (2.0 * g / a).sqrt(), a);
            let height = curve(|s| s.height, (g / a).sqrt(), 2.0 * a);
            let worst = |simulated: &[(f64, f64)], series: &str, keep: &dyn Fn(f64) -> bool| {
                martin_moyce(series)
                    .into_iter()
                    .filter(|(x, _)| keep(*x))
                    .filter_map(|(x, measured)| {
                        interpolate(simulated, x).map(|s| ((s - measured) / measured).abs())
                    })
                    .fold(None, |worst: Option<f64>, e| {
                        Some(worst.map_or(e, |w| w.max(e)))
                    })
            };
            let densities: Vec<f64> = run.records.iter().filter_map(|s| s.density_error).collect();
            let settled = &densities[densities.len() * 3 / 4..];
            Some(DamAgreement {
                label: run.label.clone(),
                particles: run.particles,
                front: worst(&front, "front", &|t| (1.0..=3.0).contains(&t)),
                height: worst(&height, "height", &|tau| tau <= 3.0),
                density: median(settled.to_vec()),
            })
        })
        .collect()
}

/// Gravity's magnitude (m/s²) of a run: as its runs record it, else (files written before
/// runs recorded it) from the config, else standard gravity.
pub fn gravity(results: &RunResults) -> f64 {
    if let Some(g) = results.runs.iter().find_map(|r| r.gravity) {
        return (g as f64).abs().max(1e-9);
    }
    results
        .config
        .pointer("/sph/gravity")
        .and_then(|g| g.as_f64())
        .unwrap_or(9.81)
        .abs()
        .max(1e-9)
}

/// The summary table printed at the end: median ms per step per solver and size, and the
/// speed-up over `cpu-grid` at the same size.
pub fn summary_table(results: &RunResults) -> String {
    let label = |run: &crate::results::SolverRun| {
        if run.status == "completed" {
            run.label.clone()
        } else {
            format!("{} ({})", run.label, run.status)
        }
    };
    // The solver column fits the longest label.
    let width = results
        .runs
        .iter()
        .map(|run| label(run).chars().count())
        .fold(44, usize::max);
    let mut out = format!(
        "{:<width$} {:>10} {:>12} {:>10} {:>10}\n",
        "solver", "particles", "median ms", "vs grid", "max visits"
    );
    for run in &results.runs {
        let grid = results
            .runs
            .iter()
            .find(|r| r.finder == crate::solvers::BASELINE && r.particles == run.particles)
            .and_then(|r| r.summary.median_ms);
        let median = run.summary.median_ms;
        let speedup = match (grid, median) {
            (Some(g), Some(m)) if m > 0.0 => format!("{:.2}x", g / m),
            _ => "-".into(),
        };
        out.push_str(&format!(
            "{:<width$} {:>10} {:>12} {:>10} {:>10}\n",
            label(run),
            run.particles,
            median.map_or("-".into(), |m| format!("{m:.3}")),
            speedup,
            run.summary.max_visits.map_or("-".into(), |v| v.to_string()),
        ));
    }
    if results.machine.software_adapter {
        out.push_str(
            "GPU figures are from a software driver: correctness only, not a speed measure.\n",
        );
    }
    out
}

/// One line saying how the runs' neighbour sets compared with the reference's at the check
/// steps, as `run` prints it under the summary: the reference (the config's, or the default of
/// each size), and every check identical, or which differed (each difference was also reported
/// as it happened); empty where nothing was checked.
pub fn checks_summary(results: &RunResults) -> String {
    let checks: Vec<(&crate::results::SolverRun, &crate::results::CheckRecord)> = results
        .runs
        .iter()
        .flat_map(|run| run.checks.iter().map(move |check| (run, check)))
        .collect();
    if checks.is_empty() {
        return String::new();
    }
    let mut steps: Vec<usize> = checks.iter().map(|(_, check)| check.step).collect();
    steps.sort_unstable();
    steps.dedup();
    let steps: Vec<String> = steps.iter().map(usize::to_string).collect();
    let runs = results
        .runs
        .iter()
        .filter(|run| !run.checks.is_empty())
        .count();
    // The config's reference, or the default one of each checked size (as the harness picks).
    let mut references: Vec<String> = match results.config["reference"].as_str() {
        Some(named) => vec![named.to_string()],
        None => checks
            .iter()
            .map(|(run, _)| crate::solvers::default_reference(run.particles).to_string())
            .collect(),
    };
    references.sort();
    references.dedup();
    let reference = format!("{}'s", references.join(" and "));
    let different: Vec<String> = checks
        .iter()
        .filter(|(_, check)| check.status != "identical")
        .map(|(run, check)| {
            format!(
                "{} ({} particles) at step {}: {} missing, {} extra",
                run.label, run.particles, check.step, check.missing, check.extra
            )
        })
        .collect();
    let of = format!(
        "{} checks of {runs} runs at steps {}",
        checks.len(),
        steps.join(", ")
    );
    if different.is_empty() {
        format!("neighbour sets: identical to {reference} in all {of}\n")
    } else {
        format!(
            "neighbour sets: {} of {of} DIFFER from {reference}:\n  {}\n",
            different.len(),
            different.join("\n  ")
        )
    }
}

/// How each dam-break run agrees with Martin & Moyce (1952), as `run` prints it: a header
/// and a line per run; empty where no run is a dam break.
pub fn dam_agreement_table(results: &RunResults) -> String {
    let agreement = martin_moyce_agreement(results);
    if agreement.is_empty() {
        return String::new();
    }
    let mut table = String::from(
        "against Martin & Moyce (1952): largest relative error of the front (T in [1, 3]) and of the column height (τ <= 3), and the settled density error\n",
    );
    let percent = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{:.1} %", 100.0 * v));
    // The label column fits the longest label.
    let width = agreement
        .iter()
        .map(|a| a.label.chars().count())
        .fold(40, usize::max);
    for a in agreement {
        table.push_str(&format!(
            "  {:<width$} {:>8} particles  front {:>8}  height {:>8}  density {:>8}\n",
            a.label,
            a.particles,
            percent(a.front),
            percent(a.height),
            percent(a.density)
        ));
    }
    table
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The committed reference run of the default config, whose labels include one longer
    /// than the dam table's narrowest label column (`gpu-quadtree-pca every 0.01 s, 5 steps
    /// late`).
    fn default_reference() -> RunResults {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("results/default/results.json");
        RunResults::load(&path).unwrap()
    }

    #[test]
    fn the_checks_line_counts_every_check_and_names_each_that_differs() {
        let mut results = default_reference();
        let checks: usize = results.runs.iter().map(|run| run.checks.len()).sum();
        assert!(checks > 0);
        let line = checks_summary(&results);
        assert!(
            line.starts_with(&format!(
                "neighbour sets: identical to cpu-brute's in all {checks} checks of {} runs at steps 0, ",
                results.runs.len()
            )),
            "{line}"
        );
        let run = &mut results.runs[1];
        run.checks[1].status = crate::results::CheckStatus::Different;
        (run.checks[1].missing, run.checks[1].extra) = (3, 1);
        let (label, particles, step) = (run.label.clone(), run.particles, run.checks[1].step);
        let line = checks_summary(&results);
        assert!(line.contains(&format!("1 of {checks} checks")), "{line}");
        assert!(
            line.contains(&format!(
                "{label} ({particles} particles) at step {step}: 3 missing, 1 extra"
            )),
            "{line}"
        );
        for run in &mut results.runs {
            run.checks.clear();
        }
        assert_eq!(checks_summary(&results), "");
    }

    #[test]
    fn the_tables_columns_line_up_whatever_the_labels_length() {
        let results = default_reference();
        let longest = results.runs.iter().map(|r| r.label.len()).max().unwrap();
        assert!(
            longest > 40,
            "no label longer than 40 characters: {longest}"
        );
        let summary = summary_table(&results);
        let rows: Vec<&str> = summary.lines().skip(1).collect();
        let particles_at: Vec<usize> = results
            .runs
            .iter()
            .zip(&rows)
            .map(|(run, row)| row.find(&format!(" {:>10} ", run.particles)).unwrap())
            .collect();
        assert!(
            particles_at.windows(2).all(|w| w[0] == w[1]),
            "the particles column moves:\n{summary}"
        );
        let dam = dam_agreement_table(&results);
        let dam_particles_at: Vec<usize> = dam
            .lines()
            .skip(1)
            .map(|row| row.find(" particles  front").unwrap())
            .collect();
        assert!(
            dam_particles_at.windows(2).all(|w| w[0] == w[1]),
            "the particles column moves:\n{dam}"
        );
    }
}
