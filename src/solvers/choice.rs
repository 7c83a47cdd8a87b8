//! A finder as `check`, `bench` and a config's `finders` name it: a registry name, optionally
//! with values of its parameters (`cpu-verlet(skin=0.1)`). [`FinderChoice::parse`] reads such
//! a spec against the registry and the entry's declared [`super::Parameter`]s, and
//! [`split_specs`] splits a comma-separated list of them; `select` builds its lists from them.

use super::parameters::ParameterValues;
use super::registry::{SolverEntry, named};
use crate::error::InputError;

/// A finder and the values it is made with, as `check` and `bench` take them.
#[derive(Clone)]
pub struct FinderChoice {
    /// The registry entry.
    pub entry: &'static SolverEntry,
    /// Its parameter values.
    pub parameters: ParameterValues,
    /// The parameters the spec gave values, in its order (the label shows them, and a run
    /// does not sweep them).
    pub given: Vec<&'static str>,
}

impl FinderChoice {
    /// `entry` at its defaults.
    pub fn of(entry: &'static SolverEntry) -> Self {
        Self {
            entry,
            parameters: entry.defaults(),
            given: Vec::new(),
        }
    }

    /// Reads a finder spec: a registry name, optionally with values of its parameters,
    /// `cpu-verlet(skin=0.1)` or `name(a=1; b=2)` (`;` or `,` between values). A parameter
    /// the finder does not declare, one that only whole runs use, or a value out of range is
    /// an error naming `source` and `field`.
    pub fn parse(spec: &str, source: &str, field: &str) -> Result<Self, InputError> {
        let spec = spec.trim();
        let (name, arguments) = match spec.split_once('(') {
            Some((name, rest)) => {
                let Some(arguments) = rest.strip_suffix(')') else {
                    return Err(InputError::new(
                        source,
                        field,
                        format!(
                            "`{spec}`: a finder spec is `name` or `name(parameter=value, ...)`"
                        ),
                    ));
                };
                (name.trim(), Some(arguments))
            }
            None => (spec, None),
        };
        let entry = named(name, source, field)?;
        let mut choice = Self::of(entry);
        let Some(arguments) = arguments else {
            return Ok(choice);
        };
        for argument in arguments.split([',', ';']).map(str::trim) {
            if argument.is_empty() {
                continue;
            }
            let refuse = |message: String| InputError::new(source, field, message);
            let (key, value) = argument.split_once('=').ok_or_else(|| {
                refuse(format!("`{argument}` in `{spec}`: give `parameter=value`"))
            })?;
            let (key, value) = (key.trim(), value.trim());
            let parameter = entry
                .parameters
                .iter()
                .find(|p| p.name == key)
                .ok_or_else(|| {
                    refuse(format!(
                        "{} has no parameter `{key}`; it takes: {}",
                        entry.name,
                        entry.parameter_names()
                    ))
                })?;
            if parameter.runs_only {
                return Err(refuse(format!(
                    "{key} of {} acts only between the steps of a run; sweep it in a config's `sweeps`",
                    entry.name
                )));
            }
            if choice.given.contains(&parameter.name) {
                return Err(refuse(format!(
                    "{key} is given twice in `{spec}`; give each parameter once"
                )));
            }
            let number: f64 = value
                .parse()
                .map_err(|_| refuse(format!("{key} = `{value}` in `{spec}` is not a number")))?;
            parameter.validate(number, source, field)?;
            choice.parameters.set(parameter.name, number);
            choice.given.push(parameter.name);
        }
        Ok(choice)
    }

    /// The name in tables and reports: the registry name, with the values when the spec
    /// gave any (`cpu-verlet(skin=0.1)`).
    pub fn label(&self) -> String {
        if self.given.is_empty() {
            return self.entry.name.to_string();
        }
        let values: Vec<String> = self
            .given
            .iter()
            .filter_map(|&name| self.parameters.get(name).map(|v| format!("{name}={v}")))
            .collect();
        format!("{}({})", self.entry.name, values.join(", "))
    }

    /// Makes the finder, or says why it cannot run here.
    pub fn create(&self) -> Result<Box<dyn crate::neighbours::NeighbourFinder>, String> {
        (self.entry.create)(&self.parameters)
    }
}

/// Splits a comma-separated list of finder specs, keeping commas inside parentheses:
/// `cpu-grid,cpu-verlet(skin=0.1, x=2)` is two specs.
pub fn split_specs(text: &str) -> Vec<String> {
    let mut specs = Vec::new();
    let mut depth = 0usize;
    let mut current = String::new();
    for c in text.chars() {
        match c {
            '(' => depth += 1,
            ')' => depth = depth.saturating_sub(1),
            ',' if depth == 0 => {
                specs.push(std::mem::take(&mut current).trim().to_string());
                continue;
            }
            _ => {}
        }
        current.push(c);
    }
    specs.push(current.trim().to_string());
    specs.retain(|s| !s.is_empty());
    specs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_give_values_in_range_and_refuse_the_rest() {
        let choice = FinderChoice::parse("cpu-verlet(skin=0.25)", "--finders", "").unwrap();
        assert_eq!(choice.parameters.get("skin"), Some(0.25));
        assert_eq!(choice.label(), "cpu-verlet(skin=0.25)");
        let plain = FinderChoice::parse("cpu-verlet", "--finders", "").unwrap();
        assert_eq!(plain.label(), "cpu-verlet");
        assert!(plain.parameters.get("skin").is_some());
        for bad in [
            "cpu-verlet(skin=-1)",
            "cpu-verlet(skin=abc)",
            "cpu-verlet(radius=1)",
            "cpu-verlet(skin=0.1",
            "gpu-quadtree-swap(reorder_every=1)",
            "gpu-quadtree-swap(swap_passes=1.5)",
            "cpu-verlet(skin=0.1, skin=0.2)",
        ] {
            assert!(
                FinderChoice::parse(bad, "--finders", "").is_err(),
                "{bad} was taken"
            );
        }
        let twice = FinderChoice::parse("cpu-verlet(skin=0.1; skin=0.1)", "f", "").err();
        assert!(
            twice.is_some_and(|error| error.message.contains("skin is given twice")),
            "a repeated parameter names itself"
        );
        let swap = FinderChoice::parse("gpu-quadtree-swap(swap_passes=4)", "f", "").unwrap();
        assert_eq!(swap.parameters.whole("swap_passes"), Some(4));
    }

    #[test]
    fn lists_of_specs_split_outside_parentheses() {
        assert_eq!(
            split_specs("cpu-grid, cpu-verlet(skin=0.1, x=2),cpu-brute"),
            ["cpu-grid", "cpu-verlet(skin=0.1, x=2)", "cpu-brute"]
        );
        assert!(split_specs(" , ").is_empty());
    }
}
