//! The `neighbench` command line: argument parsing and exit codes only; the work is in the
//! library.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use neighbench::check::{self, CheckReport};
use neighbench::config::{Config, validate_finder_names};
use neighbench::harness;
use neighbench::solvers::choice::split_specs;
use neighbench::{Error, InputError};

/// The config that `neighbench` with no arguments runs.
const DEFAULT_CONFIG: &str = "bench-configs/default.json";

#[derive(Parser)]
#[command(
    name = "neighbench",
    version,
    about = "Fixed-radius neighbour search in particle fluids: exact cross-checks and benchmarks",
    after_help = "Exit codes: 0 success, 1 a finder differs, 2 bad input or a required finder \
                  cannot run, 3 something failed while running (a finder, a blow-up, a write); \
                  every finished result is still written. `run`, `check` and `bench` stopped by \
                  SIGINT or SIGTERM write what they finished and exit 130 or 143.\n\
                  With no command, runs `run bench-configs/default.json`."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Runs a config through every solver: times, records, checks, results.json and figures.
    Run {
        /// The config file (bench-configs/*.json).
        config: PathBuf,
        /// The folder for results.json and figures (default: results/local/<config name>,
        /// ignored by git; the committed references in results/ are written only by --out).
        /// The run replaces the folder whole, so an existing one must hold only what an
        /// earlier run wrote (its neighbench-manifest.json names every file): anything else,
        /// or a mount point, is refused before any work and nothing is deleted. A symlink is
        /// followed.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Continues the earlier run of the same config into the same folder: the work a
        /// killed run left beside it, or the finished cases a run stopped by a signal landed.
        /// Completed cases are kept as they are; the others run. Refused (exit 2, nothing
        /// touched) when the earlier run had another config or overrides, another build or
        /// another machine. With no earlier run, starts afresh.
        #[arg(long)]
        resume: bool,
        /// Writes particle states as VTK files (for ParaView) every this many steps.
        #[arg(long, value_name = "EVERY", default_value_t = 0)]
        vtk: usize,
        /// Replaces the config's finders (comma-separated; `name(parameter=value)` fixes a
        /// parameter, as `neighbench finders` lists them).
        #[arg(long)]
        finders: Option<Vec<String>>,
        /// Replaces the config's particle counts (comma-separated).
        #[arg(long, value_delimiter = ',')]
        particles: Option<Vec<usize>>,
        /// Replaces the config's number of timed steps.
        #[arg(long)]
        steps: Option<usize>,
    },
    /// Redraws the figures of a results file, beside it, without rerunning.
    Plot {
        /// A results.json written by `neighbench run`, or the folder holding it (a run's
        /// --out).
        results: PathBuf,
        /// `screen` (default): PNG and SVG, 1200×800, with titles and the machine in a footer.
        /// `paper`: vector only (`STEM.paper.svg` and `STEM.paper.pdf`), no title or footer,
        /// --width inches wide with type at print size. Both write each figure's numbers as
        /// `STEM.csv`.
        #[arg(long, value_parser = ["screen", "paper"], default_value = "screen")]
        style: String,
        /// With --style paper: the printed width in inches, 3.5 (one column) or 7 (a page).
        #[arg(long, value_parser = ["3.5", "7"], default_value = "7", requires = "style")]
        width: String,
    },
    /// Compares every finder with the reference on a points file or on a config's states.
    Check(CheckArgs),
    /// Times finders on a point file: one untimed call, then --repeat timed calls each.
    Bench {
        /// A point file: CSV with columns x, y, z (by name, or three and no header), .npy of
        /// shape (N, 3) or with fields x, y, z, legacy or XML VTK, PLY, XYZ, or a LAMMPS dump
        /// or data file.
        #[arg(long)]
        points: PathBuf,
        /// The support radius h (or --radii, one per point).
        #[arg(long, allow_hyphen_values = true)]
        radius: Option<String>,
        /// A second point set, per-particle radii, a periodic box.
        #[command(flatten)]
        search: SearchArgs,
        /// Finders to time, comma-separated, each optionally with parameter values as in
        /// `cpu-verlet(skin=0.1)` (default: every registered finder at its defaults, cpu-brute
        /// only up to 20,000 points).
        #[arg(long)]
        finders: Option<Vec<String>>,
        /// Timed calls per finder, at the least.
        #[arg(long, default_value_t = 11)]
        repeat: usize,
        /// Goes on timing each finder until this many seconds of timed calls have passed.
        #[arg(long, default_value_t = 0.0)]
        min_time: f64,
        /// Stops timing a finder once this many seconds of timed calls have passed (one call
        /// at the least), even before --repeat calls.
        #[arg(long)]
        max_time: Option<f64>,
        /// Worker threads of the CPU finders (default: every core), to measure scaling; with
        /// several counts (`1,2`), each finder is timed at each, as a finder of its own.
        #[arg(long, value_delimiter = ',')]
        threads: Vec<usize>,
        /// Times the finders in rounds, one call of each per round (the order reversed every
        /// other round), rather than each finder's calls in a row: on a machine whose speed
        /// drifts, their ratios then come from the same minutes.
        #[arg(long)]
        interleave: bool,
        /// Writes the report as JSON to this file.
        #[arg(long)]
        report: Option<PathBuf>,
    },
    /// Compares two results files or two bench reports: per solver and size, both medians
    /// and their ratio, and the machine-independent values (pairs, visits, fronts, checks).
    Compare {
        /// The first results.json (or the run's folder holding it) or bench report (A).
        a: PathBuf,
        /// The second (B).
        b: PathBuf,
        /// A noise threshold (0.1 for 10 %): each row gets a verdict, and a slowdown beyond
        /// it, or any machine-independent difference, exits 1.
        #[arg(long)]
        threshold: Option<f64>,
    },
    /// Lists the registered finders.
    Finders,
}

/// The arguments of `neighbench check`.
#[derive(clap::Args)]
struct CheckArgs {
    /// A config file (bench-configs/*.json); omit when using --points.
    config: Option<PathBuf>,
    /// A point file: CSV with columns x, y, z (by name, or three and no header), .npy of shape
    /// (N, 3) or with fields x, y, z, legacy or XML VTK, PLY or XYZ (ids in file order), or a
    /// LAMMPS dump or data file (ids in atom-id order).
    #[arg(long, conflicts_with = "config")]
    points: Option<PathBuf>,
    /// The support radius h, with --points (or --radii, one per point).
    #[arg(long, allow_hyphen_values = true)]
    radius: Option<String>,
    /// A second point set, per-particle radii, a periodic box.
    #[command(flatten)]
    search: SearchArgs,
    /// Finders to compare, comma-separated, each optionally with parameter values as in
    /// `cpu-verlet(skin=0.1)` (default: every registered finder at its defaults, cpu-brute only
    /// up to 20,000 points; none with --lists).
    #[arg(long)]
    finders: Option<Vec<String>>,
    /// The reference finder (default: cpu-brute up to 100,000 particles, cpu-grid above).
    #[arg(long)]
    reference: Option<String>,
    /// Candidate neighbour lists to check, with --points: pairs `i,j` as CSV or as a .npy
    /// array of shape (M, 2), or CSR as a .npz (arrays `offsets` and `ids`) or as JSON
    /// `{"offsets": [...], "ids": [...]}`, or a LAMMPS dump local of pairs of atom ids (with
    /// --points a LAMMPS dump whose ids map them).
    #[arg(long, requires = "points")]
    lists: Option<PathBuf>,
    /// With --lists: what the verdict is computed on. `given` (default): the exact predicate
    /// d² <= h² on the points and radius as given, differences within the rounding band of
    /// --precision counted as boundary. `snapped`: the points snapped onto neighbench's
    /// lattice, h in f32, no band (write them with --write-snapped).
    #[arg(long, requires = "lists", value_parser = ["given", "snapped"], default_value = "given")]
    points_as: String,
    /// With --lists: the arithmetic the candidate's search used (f32 or f64), from which the
    /// band of undecidable pairs near h is derived.
    #[arg(long, requires = "lists", value_parser = ["f32", "f64"], default_value = "f64")]
    precision: String,
    /// Writes the points snapped onto neighbench's lattice for the radius, as CSV x,y,z, to
    /// this file, so that another search can run on exactly the points `--points-as snapped`
    /// judges.
    #[arg(long, requires = "points")]
    write_snapped: Option<PathBuf>,
    /// Writes the report as JSON to this file.
    #[arg(long)]
    report: Option<PathBuf>,
}

/// What `check --points` and `bench` may search beyond one point set with one radius in an
/// open box. `cpu-brute` and `cpu-grid` search all of it; other finders are refused it by name.
#[derive(clap::Args)]
struct SearchArgs {
    /// A second point set the points search against, such as boundary particles (any points
    /// format): its points are found and do not search, and their ids in lists follow the
    /// ids of --points.
    #[arg(long, requires = "points")]
    against: Option<PathBuf>,
    /// A radius for each point of --points in place of --radius: one number per line, or a
    /// .npy of shape (N,). A pair's radius is the larger of its two, so lists stay symmetric.
    #[arg(long, requires = "points", conflicts_with = "radius")]
    radii: Option<PathBuf>,
    /// With --radii and --against: a radius for each point of --against.
    #[arg(long, requires = "radii")]
    against_radii: Option<PathBuf>,
    /// A periodic box, LX,LY,LZ (or one length for a cube): distances are minimum images.
    /// Each length must be above 2h, and the points must span less than it.
    #[arg(long = "box", value_name = "LX,LY,LZ", requires = "points")]
    periodic_box: Option<String>,
}

impl SearchArgs {
    /// The files and values of the search, with `--points` and `--radius` as typed.
    fn files<'a>(
        &'a self,
        points: &'a Path,
        radius: Option<&str>,
    ) -> Result<check::PointsFiles<'a>, InputError> {
        Ok(check::PointsFiles {
            points,
            radius: radius.map(parse_radius).transpose()?,
            against: self.against.as_deref(),
            radii: self.radii.as_deref(),
            against_radii: self.against_radii.as_deref(),
            periodic_box: self
                .periodic_box
                .as_deref()
                .map(check::parse_box)
                .transpose()?,
        })
    }

    /// The input files, with their flags, that an output must not overwrite.
    fn inputs(&self) -> Vec<(&Path, &'static str)> {
        let mut inputs = Vec::new();
        inputs.extend(self.against.as_deref().map(|p| (p, "--against")));
        inputs.extend(self.radii.as_deref().map(|p| (p, "--radii")));
        inputs.extend(
            self.against_radii
                .as_deref()
                .map(|p| (p, "--against-radii")),
        );
        inputs
    }
}

/// The radius as typed, in f64; it must also be a positive finite f32, since the finders
/// search the lattice of its f32.
fn parse_radius(text: &str) -> Result<f64, InputError> {
    let value: f64 = text
        .trim()
        .parse()
        .map_err(|_| InputError::new("--radius", "", format!("`{text}` is not a number")))?;
    if !(value.is_finite() && value > 0.0) {
        return Err(InputError::new(
            "--radius",
            "",
            format!("must be a positive finite number, got {text}"),
        ));
    }
    let single = value as f32;
    if !(single.is_finite() && single > 0.0) {
        return Err(InputError::new(
            "--radius",
            "",
            format!(
                "{text} is out of f32's range (about 1.2e-38 to 3.4e38), which the finders search in"
            ),
        ));
    }
    Ok(value)
}

/// `neighbench check`: the report, and where it is to be written (the caller prints the
/// verdict first, so that a failed write never hides it).
fn run_check(arguments: CheckArgs) -> Result<(CheckReport, Option<PathBuf>), Error> {
    refuse_bad_check_outputs(&arguments)?;
    install_interrupts()?;
    let report = match (&arguments.config, &arguments.points) {
        (_, Some(points)) => check_points_given(&arguments, points)?,
        (Some(path), None) => check_config_given(&arguments, path)?,
        (None, None) => {
            return Err(InputError::new(
                "check",
                "",
                "give a config file, or --points FILE --radius H",
            )
            .into());
        }
    };
    Ok((report, arguments.report))
}

/// `check`'s outputs are checked before any work, so that a verdict is never lost to a bad
/// path: neither may be one of the inputs, and both must be writable.
fn refuse_bad_check_outputs(arguments: &CheckArgs) -> Result<(), Error> {
    let mut inputs: Vec<(&Path, &str)> = Vec::new();
    inputs.extend(arguments.points.as_deref().map(|p| (p, "--points")));
    inputs.extend(arguments.lists.as_deref().map(|p| (p, "--lists")));
    inputs.extend(arguments.config.as_deref().map(|p| (p, "CONFIG")));
    inputs.extend(arguments.search.inputs());
    for (output, flag) in [
        (&arguments.report, "--report"),
        (&arguments.write_snapped, "--write-snapped"),
    ] {
        if let Some(output) = output {
            neighbench::io::refuse_overwriting_input(output, flag, &inputs)?;
            neighbench::io::check_writable(output, flag)?;
        }
    }
    Ok(())
}

/// `check --points FILE --radius H`, with `--lists`, `--write-snapped` and the rest.
fn check_points_given(arguments: &CheckArgs, points: &Path) -> Result<CheckReport, Error> {
    let files = arguments
        .search
        .files(points, arguments.radius.as_deref())?;
    if let Some(snapped) = &arguments.write_snapped {
        let radius = match (files.radius, &files) {
            (Some(radius), files) if files.against.is_none() && files.periodic_box.is_none() => {
                radius
            }
            _ => {
                return Err(InputError::new(
                    "--write-snapped",
                    "",
                    "writes one point set snapped for one radius in an open box; a second set, per-particle radii and periodic boxes are judged on the points as given",
                )
                .into());
            }
        };
        let read = neighbench::points::read_points(points)?;
        let written = neighbench::verify::write_snapped_points(&read, radius, snapped)?;
        eprintln!(
            "wrote {written} points snapped onto the lattice of h = {} to {}",
            radius as f32,
            snapped.display()
        );
    }
    let lists = arguments.lists.as_deref().map(|path| check::ListsCheck {
        path,
        judged_on: if arguments.points_as == "snapped" {
            neighbench::verify::JudgedOn::Snapped
        } else {
            neighbench::verify::JudgedOn::Given
        },
        precision: if arguments.precision == "f32" {
            neighbench::verify::Precision::F32
        } else {
            neighbench::verify::Precision::F64
        },
    });
    check::check_points(
        &files,
        arguments.finders.as_deref(),
        arguments.reference.as_deref(),
        lists,
    )
}

/// `check CONFIG`: the flags replace the config's finders and reference, checked as flags so
/// that an error blames the flag, not the file.
fn check_config_given(arguments: &CheckArgs, path: &Path) -> Result<CheckReport, Error> {
    if arguments.radius.is_some() {
        return Err(InputError::new(
            "--radius",
            "",
            "applies to --points only; a config's radius comes from its scene and sph fields",
        )
        .into());
    }
    let mut config = Config::load(path)?;
    let source = path.display().to_string();
    if let Some(finders) = &arguments.finders {
        validate_finder_names("--finders", "", finders)?;
        config.finders = Some(finders.clone());
    }
    if let Some(reference) = &arguments.reference {
        validate_finder_names("--reference", "", std::slice::from_ref(reference))?;
        config.reference = Some(reference.clone());
    }
    config.validate(&source)?;
    if let Some(report) = &arguments.report {
        let named = config.input_files();
        let inputs: Vec<(&Path, &str)> = named
            .iter()
            .map(|(path, origin)| (path.as_path(), *origin))
            .collect();
        neighbench::io::refuse_overwriting_input(report, "--report", &inputs)?;
    }
    check::check_config(&config, &source, |line| eprintln!("{line}"))
}

/// From here SIGINT and SIGTERM ask the command to stop where it looks: it keeps what it
/// finished, writes it and exits 130 or 143.
fn install_interrupts() -> Result<(), Error> {
    neighbench::interrupt::install().map_err(|source| Error::Io {
        path: "signal handlers".into(),
        source,
    })
}

/// Where `run` writes and how: `--out`, `--resume`, `--vtk`.
struct RunOutput {
    out: Option<PathBuf>,
    resume: bool,
    vtk: usize,
}

fn run_config(
    config_path: &Path,
    output: RunOutput,
    overrides: neighbench::config::Overrides,
) -> Result<bool, Error> {
    let RunOutput {
        out,
        resume,
        vtk: vtk_every,
    } = output;
    let mut config = Config::load(config_path)?;
    let source = config_path.display().to_string();
    let warnings = config.apply_overrides(overrides)?;
    config.validate(&source)?;
    let out = out.unwrap_or_else(|| harness::default_out(&config));
    harness::refuse_out_holding_inputs(&out, config_path, &config)?;
    // From here SIGINT and SIGTERM stop the run after its current step, with every finished
    // case written.
    install_interrupts()?;
    let outcome = harness::run(
        &config,
        &source,
        &harness::RunOptions {
            out: out.clone(),
            vtk_every,
            warnings,
            resume,
        },
    )?;
    print!("{}", neighbench::analysis::summary_table(&outcome.results));
    print!("{}", neighbench::analysis::checks_summary(&outcome.results));
    print!(
        "{}",
        neighbench::analysis::dam_agreement_table(&outcome.results)
    );
    let interrupted = outcome.interrupted;
    let (failures, any_different) = (outcome.failures, outcome.any_different);
    let reason = outcome.results.reason.clone();
    let results_path = land(outcome, vtk_every)?;
    if let Some(signal) = interrupted {
        eprintln!(
            "neighbench: {} (the finished cases are in {})",
            reason.as_deref().unwrap_or("interrupted"),
            results_path.display()
        );
        return Err(Error::Interrupted(signal));
    }
    if failures > 0 {
        return Err(Error::Failed(format!(
            "{} (every other case is in {})",
            reason.as_deref().unwrap_or("some cases failed"),
            results_path.display()
        )));
    }
    Ok(!any_different)
}

/// Lands the run's folder (`harness::land`) and prints where everything went; returns the
/// results file's path.
fn land(outcome: harness::RunOutcome, vtk_every: usize) -> Result<PathBuf, Error> {
    let landed = harness::land(outcome)?;
    println!("results: {}", landed.results.display());
    println!(
        "figures: {}",
        landed
            .figures
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    if vtk_every > 0 {
        println!("VTK files: {}", landed.folder.join("vtk").display());
    }
    Ok(landed.results)
}

/// `neighbench bench`: prints the table, writes the report; true when the finders agree.
fn run_bench(
    files: &check::PointsFiles,
    search: &SearchArgs,
    finders: Option<Vec<String>>,
    sampling: neighbench::bench::Sampling,
    thread_counts: &[usize],
    report: Option<PathBuf>,
) -> Result<bool, Error> {
    if let Some(report) = &report {
        let mut inputs = vec![(files.points, "--points")];
        inputs.extend(search.inputs());
        neighbench::io::refuse_overwriting_input(report, "--report", &inputs)?;
        neighbench::io::check_writable(report, "--report")?;
    }
    install_interrupts()?;
    let progress = |line: &str| eprintln!("{line}");
    let bench = if thread_counts.len() > 1 {
        neighbench::bench::bench_points_across_threads(
            files,
            finders.as_deref(),
            sampling,
            thread_counts,
            progress,
        )?
    } else {
        neighbench::bench::bench_points(files, finders.as_deref(), sampling, progress)?
    };
    print!("{}", bench.table());
    if let Some(path) = report {
        neighbench::io::write_json_atomically(&path, &bench)?;
    }
    // The table says what was cut short; the finders timed before are kept.
    if let (Some(_), Some(signal)) = (&bench.interrupted, neighbench::interrupt::requested()) {
        return Err(Error::Interrupted(signal));
    }
    if !bench.failed.is_empty() {
        let names: Vec<&str> = bench.failed.iter().map(|f| f.name.as_str()).collect();
        return Err(Error::Failed(format!(
            "{} failed; every other finder's timings are kept",
            names.join(", ")
        )));
    }
    Ok(bench.agree())
}

/// `neighbench compare`: the table, and with a threshold exit 1 on a regression beyond it or
/// on any machine-independent difference.
fn run_compare(a: &Path, b: &Path, threshold: Option<f64>) -> Result<ExitCode, Error> {
    use neighbench::compare::{Compared, compare_files};
    if let Some(t) = threshold
        && !(t.is_finite() && t >= 0.0)
    {
        return Err(InputError::new(
            "--threshold",
            "",
            format!("must be a fraction >= 0 (0.1 for 10 %), got {t}"),
        )
        .into());
    }
    let comparison = compare_files(
        &Compared::load(&results_file(a))?,
        &Compared::load(&results_file(b))?,
    )?;
    print!("{}", comparison.table_with(threshold));
    let Some(threshold) = threshold else {
        return Ok(ExitCode::SUCCESS);
    };
    let regressions = comparison.regressions(threshold);
    for line in &regressions {
        eprintln!("neighbench: regression: {line}");
    }
    if !comparison.machine_independent.is_empty() {
        eprintln!("neighbench: machine-independent values differ (see the table)");
    }
    Ok(
        if regressions.is_empty() && comparison.machine_independent.is_empty() {
            ExitCode::SUCCESS
        } else {
            ExitCode::from(1)
        },
    )
}

fn exit_with(result: Result<bool, Error>) -> ExitCode {
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => {
            eprintln!("neighbench: some solver returned different neighbour sets");
            ExitCode::from(1)
        }
        Err(error) => {
            eprintln!("neighbench: {error}");
            ExitCode::from(error.exit_code() as u8)
        }
    }
}

fn main() -> ExitCode {
    // SAFETY: the first thing the process does, while it has one thread.
    #[cfg(unix)]
    unsafe {
        neighbench::gpu::context::quiet_display_runtime()
    };
    let cli = Cli::parse();
    if let Err(error) = neighbench::solvers::check_environment() {
        eprintln!("neighbench: {error}");
        return ExitCode::from(2);
    }
    if cli.command.is_none() && !Path::new(DEFAULT_CONFIG).is_file() {
        eprintln!(
            "neighbench: no command given, and {DEFAULT_CONFIG} (the default comparison) is not in this folder: run neighbench from the repository's root, or give a command (neighbench --help)"
        );
        return ExitCode::from(2);
    }
    let mut command = cli.command.unwrap_or_else(|| {
        eprintln!("no command given: running `neighbench run {DEFAULT_CONFIG}`");
        Command::Run {
            config: PathBuf::from(DEFAULT_CONFIG),
            out: None,
            resume: false,
            vtk: 0,
            finders: None,
            particles: None,
            steps: None,
        }
    });
    if let Err(error) = split_finder_lists(&mut command) {
        eprintln!("neighbench: {error}");
        return ExitCode::from(2);
    }
    match command {
        Command::Run {
            config,
            out,
            resume,
            vtk,
            finders,
            particles,
            steps,
        } => exit_with(run_config(
            &config,
            RunOutput { out, resume, vtk },
            neighbench::config::Overrides {
                finders,
                particles,
                steps,
            },
        )),
        Command::Plot {
            results,
            style,
            width,
        } => exit_with(plot_results(&results, plot_style(&style, &width))),
        Command::Finders => {
            print!("{}", neighbench::solvers::registry::listing());
            ExitCode::SUCCESS
        }
        Command::Bench {
            points,
            radius,
            search,
            finders,
            repeat,
            min_time,
            max_time,
            threads,
            interleave,
            report,
        } => {
            let sampling = neighbench::bench::Sampling {
                repeat,
                min_time,
                max_time,
                threads: (threads.len() == 1).then(|| threads[0]),
                interleave,
            };
            let files = match search.files(&points, radius.as_deref()) {
                Ok(files) => files,
                Err(error) => return error_exit(&error.into()),
            };
            bench_exit(run_bench(
                &files, &search, finders, sampling, &threads, report,
            ))
        }
        Command::Compare { a, b, threshold } => match run_compare(&a, &b, threshold) {
            Ok(code) => code,
            Err(error) => error_exit(&error),
        },
        Command::Check(arguments) => check_exit(run_check(arguments)),
    }
}

/// Splits each finder list at the commas outside parentheses, so that a spec may hold several
/// values: `cpu-grid,cpu-verlet(skin=0.1, other=2)`. An empty list is refused.
fn split_finder_lists(command: &mut Command) -> Result<(), InputError> {
    if let Command::Run { finders, .. }
    | Command::Bench { finders, .. }
    | Command::Check(CheckArgs { finders, .. }) = command
        && let Some(given) = finders.take()
    {
        let specs: Vec<String> = given.iter().flat_map(|g| split_specs(g)).collect();
        if specs.is_empty() {
            return Err(InputError::new(
                "--finders",
                "",
                "must name at least one finder",
            ));
        }
        *finders = Some(specs);
    }
    Ok(())
}

/// `neighbench plot`: redraws the figures beside the results file and marks them (and the
/// file) as neighbench's, so that a later `run --out` there may replace them.
/// The figure style `plot --style S --width W` names (clap has checked both values).
fn plot_style(style: &str, width: &str) -> neighbench::plot::Style {
    match style {
        "paper" => neighbench::plot::Style::Paper {
            width_inches: width.parse().unwrap_or(7.0),
        },
        _ => neighbench::plot::Style::Screen,
    }
}

fn plot_results(results: &Path, style: neighbench::plot::Style) -> Result<bool, Error> {
    let redrawn = neighbench::plot::redraw(&results_file(results), style)?;
    for removed in redrawn.removed {
        println!("removed {} (no data to draw)", removed.display());
    }
    for figure in redrawn.figures {
        println!("{}", figure.display());
    }
    Ok(true)
}

/// The results file that a `plot` or `compare` argument names: the path itself, or the
/// `results.json` inside it where it is a folder, as a run's `--out` is.
fn results_file(path: &Path) -> PathBuf {
    if path.is_dir() {
        path.join("results.json")
    } else {
        path.to_path_buf()
    }
}

/// The message and exit code of an error.
fn error_exit(error: &Error) -> ExitCode {
    eprintln!("neighbench: {error}");
    ExitCode::from(error.exit_code() as u8)
}

/// `bench`'s exit: 0 when the finders agree on the pairs, 1 when they do not.
fn bench_exit(outcome: Result<bool, Error>) -> ExitCode {
    match outcome {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => {
            eprintln!("neighbench: the finders found different numbers of pairs");
            ExitCode::from(1)
        }
        Err(error) => error_exit(&error),
    }
}

/// `check`'s table, report and exit: 3 when a finder failed or the run stopped, 1 when sets
/// differ, 0 when every one is identical.
fn check_exit(outcome: Result<(CheckReport, Option<PathBuf>), Error>) -> ExitCode {
    let (report, report_path) = match outcome {
        Ok(checked) => checked,
        Err(error) => return error_exit(&error),
    };
    print!("{}", report.table());
    if let Some(path) = report_path
        && let Err(error) = report.write(&path)
    {
        eprintln!("neighbench: the report could not be written: {error}");
        return ExitCode::from(error.exit_code() as u8);
    }
    if let (Some(reason), Some(signal)) = (&report.interrupted, neighbench::interrupt::requested())
    {
        eprintln!("neighbench: interrupted by {reason}; what was checked before is reported");
        return ExitCode::from(Error::Interrupted(signal).exit_code() as u8);
    }
    if report.any_failed() {
        if let Some(reason) = &report.stopped {
            eprintln!("neighbench: the simulation stopped: {reason}");
        }
        eprintln!("neighbench: a finder failed or the run stopped (see the table)");
        ExitCode::from(3)
    } else if report.passed() {
        ExitCode::SUCCESS
    } else {
        eprintln!("neighbench: neighbour sets differ from the reference (see the table)");
        ExitCode::from(1)
    }
}
