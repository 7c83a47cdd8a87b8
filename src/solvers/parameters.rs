//! The parameters a finder declares, and the values it is made with. A registry entry lists
//! its [`Parameter`]s (name, type, default, allowed range, doc, test values); a config sweeps
//! any of them by name (`"sweeps": {"skin": [0.05, 0.2]}`), `check` and `bench` take one value
//! each in a finder spec (`cpu-verlet(skin=0.1)`, read in `super::choice`), and the oracle
//! tests run every entry over its test values. Expansion, labels and records are generic over
//! them: nothing outside an entry knows what its parameters mean.

use std::collections::BTreeMap;

use crate::error::InputError;

/// The type and allowed range of a parameter's values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParameterKind {
    /// A real number in `[min, max]`.
    Real {
        /// The smallest allowed value.
        min: f64,
        /// The largest allowed value.
        max: f64,
    },
    /// A whole number in `[min, max]`.
    Whole {
        /// The smallest allowed value.
        min: u64,
        /// The largest allowed value.
        max: u64,
    },
}

/// One parameter a finder takes.
#[derive(Debug, Clone, Copy)]
pub struct Parameter {
    /// Its name, as in configs' `sweeps` and in finder specs.
    pub name: &'static str,
    /// Its type and range.
    pub kind: ParameterKind,
    /// The value when none is given; `None` where the finder chooses one itself.
    pub default: Option<f64>,
    /// One line for help texts, with the unit.
    pub doc: &'static str,
    /// True when only a whole run uses it (steps between re-orderings): a finder called once
    /// per set of points, as in `check` and `bench`, takes no value of it.
    pub runs_only: bool,
    /// Values the oracle tests hold the finder to, besides the default.
    pub test_values: &'static [f64],
    /// How a value reads in a run's label (`every 0.25 s`).
    pub label: fn(f64) -> String,
    /// Whether a label shows the value even at its default; otherwise only a value that a
    /// config's `sweeps` or a spec chose is shown.
    pub labelled_at_default: bool,
}

impl Parameter {
    /// Checks `value` against the type and range, naming `source` and `field` in errors.
    pub fn validate(&self, value: f64, source: &str, field: &str) -> Result<(), InputError> {
        let (fits, allowed) = match self.kind {
            ParameterKind::Real { min, max } => (
                value.is_finite() && (min..=max).contains(&value),
                format!("a number in [{min}, {max}]"),
            ),
            ParameterKind::Whole { min, max } => (
                value.fract() == 0.0 && (min as f64..=max as f64).contains(&value),
                format!("a whole number between {min} and {max}"),
            ),
        };
        if fits {
            Ok(())
        } else {
            Err(InputError::new(
                source,
                field,
                format!("{} takes {allowed}, got {value}", self.name),
            ))
        }
    }

    /// How the type and range read in help texts.
    pub fn describe_kind(&self) -> String {
        match self.kind {
            ParameterKind::Real { min, max } => format!("real in [{min}, {max}]"),
            ParameterKind::Whole { min, max } => format!("whole in [{min}, {max}]"),
        }
    }
}

/// The values one finder is made with: one per declared parameter, in declaration order,
/// `None` where the finder chooses.
#[derive(Debug, Clone, Default)]
pub struct ParameterValues {
    values: Vec<(&'static str, Option<f64>)>,
    /// The parameters given a value by [`set`](Self::set), not left at their defaults.
    chosen: Vec<&'static str>,
}

/// Two sets of values are equal when every value is, however they were chosen.
impl PartialEq for ParameterValues {
    fn eq(&self, other: &Self) -> bool {
        self.values == other.values
    }
}

impl ParameterValues {
    /// Every one of `parameters` at its default.
    pub fn defaults(parameters: &[Parameter]) -> Self {
        Self {
            values: parameters.iter().map(|p| (p.name, p.default)).collect(),
            chosen: Vec::new(),
        }
    }

    /// The value of `name`, if the finder declares it and it has one.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.values
            .iter()
            .find(|(n, _)| *n == name)
            .and_then(|(_, v)| *v)
    }

    /// The value of `name` as an `f32`, if it has one.
    pub fn real(&self, name: &str) -> Option<f32> {
        self.get(name).map(|v| v as f32)
    }

    /// The value of `name` as a whole number, if it has one.
    pub fn whole(&self, name: &str) -> Option<u64> {
        self.get(name).map(|v| v as u64)
    }

    /// Sets `name`, which must be declared, to `value`.
    pub fn set(&mut self, name: &str, value: f64) {
        if let Some(slot) = self.values.iter_mut().find(|(n, _)| *n == name) {
            slot.1 = Some(value);
            if !self.chosen.contains(&slot.0) {
                self.chosen.push(slot.0);
            }
        }
    }

    /// Whether `name` was given a value by [`set`](Self::set).
    pub fn is_chosen(&self, name: &str) -> bool {
        self.chosen.contains(&name)
    }

    /// Every parameter that has a value, in declaration order.
    pub fn given(&self) -> impl Iterator<Item = (&'static str, f64)> + '_ {
        self.values.iter().filter_map(|&(n, v)| v.map(|v| (n, v)))
    }

    /// What a results file records: every parameter that has a value, by name.
    pub fn record(&self) -> BTreeMap<String, f64> {
        self.given().map(|(n, v)| (n.to_string(), v)).collect()
    }
}

#[cfg(test)]
mod tests {
    use crate::solvers::describe;

    #[test]
    fn defaults_follow_the_declarations() {
        let swap = describe("gpu-quadtree-swap").unwrap();
        let values = swap.defaults();
        assert_eq!(values.get("reorder_every"), Some(0.0));
        assert_eq!(values.get("swap_passes"), None);
        assert_eq!(values.record().len(), 1);
        let grid = describe("cpu-grid").unwrap().defaults();
        assert_eq!(grid.record()["cells_per_radius"], 1.0);
        assert!(!grid.is_chosen("cells_per_radius"));
        let mut chosen = grid.clone();
        chosen.set("cells_per_radius", 1.0);
        assert!(chosen.is_chosen("cells_per_radius") && chosen == grid);
    }
}
