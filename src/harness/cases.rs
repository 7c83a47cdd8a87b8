//! A config's cases: every particle count × every finder × the values `sweeps` gives the
//! parameters that finder's registry entry declares, each with its label.

use crate::config::Config;
use crate::solvers::{self, FinderChoice, ParameterValues, SolverEntry};

/// One expanded case: a registry entry at one sweep point on a scene with one particle count.
#[derive(Clone)]
pub struct Case {
    /// The config with one particle count.
    pub config: Config,
    /// The registry entry.
    pub entry: &'static SolverEntry,
    /// The entry's parameter values: one point of its sweep.
    pub parameters: ParameterValues,
    /// Unique label: finder and parameters.
    pub label: String,
    /// Whether the finder was named in the config (a GPU finder that cannot run is then an
    /// error, not skipped).
    pub explicit: bool,
}

/// Every point of a finder's own parameters: one product over those the config's sweeps give
/// values, the first declared outermost; the spec's values stay fixed, the others keep their
/// defaults.
fn sweep_points(config: &Config, choice: &FinderChoice) -> Vec<ParameterValues> {
    let mut points = vec![choice.parameters.clone()];
    for parameter in choice.entry.parameters {
        if choice.given.contains(&parameter.name) {
            continue;
        }
        let Some(values) = config.parameter_sweep(parameter.name) else {
            continue;
        };
        points = points
            .iter()
            .flat_map(|point| {
                values.iter().map(move |&value| {
                    let mut point = point.clone();
                    point.set(parameter.name, value);
                    point
                })
            })
            .collect();
    }
    points
}

/// Every case of a config, in order: particle counts outermost, then finders, then each
/// finder's own parameters. A finder or a particle count listed twice runs once; the
/// warnings say so.
pub fn expand(config: &Config) -> (Vec<Case>, Vec<String>) {
    let explicit = config.finders.is_some();
    let mut warnings = Vec::new();
    let mut choices: Vec<FinderChoice> = Vec::new();
    let listed: Vec<FinderChoice> = match &config.finders {
        // The config was validated: every spec parses.
        Some(specs) => specs
            .iter()
            .filter_map(|spec| FinderChoice::parse(spec, "finders", "").ok())
            .collect(),
        None => solvers::all().into_iter().map(FinderChoice::of).collect(),
    };
    for choice in listed {
        let twice = choices
            .iter()
            .any(|c| c.entry.name == choice.entry.name && c.parameters == choice.parameters);
        if twice {
            warnings.push(format!(
                "finder {} is listed twice; it runs once",
                choice.label()
            ));
        } else {
            choices.push(choice);
        }
    }
    let mut counts: Vec<usize> = Vec::new();
    for particles in config.particle_counts() {
        if counts.contains(&particles) {
            warnings.push(format!(
                "{particles} particles is listed twice; it runs once"
            ));
        } else {
            counts.push(particles);
        }
    }
    for name in config.sweeps.keys() {
        let taken = choices
            .iter()
            .any(|c| c.entry.parameters.iter().any(|p| p.name == name));
        if !taken {
            warnings.push(format!(
                "sweeps.{name}: no finder of this run takes it; it is ignored"
            ));
        }
    }
    let mut cases = Vec::new();
    for particles in counts {
        let concrete = config.with_particles(particles);
        for choice in &choices {
            for point in sweep_points(config, choice) {
                cases.push(Case {
                    config: concrete.clone(),
                    entry: choice.entry,
                    label: choice.entry.label(&point),
                    parameters: point,
                    explicit,
                });
            }
        }
    }
    (cases, warnings)
}
