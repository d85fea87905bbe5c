//! Argument parsing and the subcommands. Each subcommand returns an
//! [`Outcome`] that maps to the exit code; errors carry their exit code
//! ([`Failure`]) so failed stages (1), bad jobs or usage (2) and an
//! unusable environment (3: cache or output folder) stay apart.

mod cache_cmd;
mod export_cmd;
mod graph_cmd;
mod output;
mod run_cmd;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, Subcommand, ValueEnum};

use robodraw::diag::Diagnostic;
use robodraw::job::JobFile;

/// Plan and run a 7-axis robot drawing a 2D pattern on a curved 3D object.
#[derive(Parser, Debug)]
#[command(name = "robodraw", version, about, long_about = None)]
struct Cli {
    /// Cache folder (default: $ROBODRAW_CACHE, else ./cache).
    #[arg(long, global = true, value_name = "DIR")]
    cache: Option<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a job: every stage that is not cached is computed and stored.
    Run {
        /// The job file (TOML).
        job: PathBuf,
        /// Stop after this stage.
        #[arg(long, value_name = "STAGE")]
        until: Option<String>,
        /// Recompute this stage even if it is cached (repeatable).
        #[arg(long, value_name = "STAGE")]
        force: Vec<String>,
        /// JSON lines on stdout, one per stage and a final `done`.
        #[arg(long)]
        json: bool,
        /// Seconds to wait for another run holding the cache lock.
        #[arg(long, default_value_t = 600.0, value_name = "SECONDS")]
        lock_timeout: f64,
        /// Serve the execute stage's telemetry to Foxglove over WebSocket
        /// while it runs (or replay it when it is cached).
        #[arg(long)]
        live: bool,
        /// Address of the live view (loopback only).
        #[arg(
            long,
            default_value = "127.0.0.1",
            value_name = "ADDR",
            requires = "live"
        )]
        live_addr: std::net::IpAddr,
        /// Port of the live view (0: any free port).
        #[arg(long, default_value_t = 8765, value_name = "PORT", requires = "live")]
        live_port: u16,
        /// Pace of the live view: simulated seconds per wall second.
        #[arg(long, default_value_t = 1.0, value_name = "FACTOR", requires = "live")]
        live_speed: f64,
    },
    /// Say, per stage, whether it is cached or why it would run. Runs nothing.
    Plan {
        /// The job file (TOML).
        job: PathBuf,
        /// Only the stages needed for this one.
        #[arg(long, value_name = "STAGE")]
        until: Option<String>,
        /// JSON lines on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Short form of `plan`: which stages are up to date.
    Status {
        /// The job file (TOML).
        job: PathBuf,
        /// JSON lines on stdout.
        #[arg(long)]
        json: bool,
    },
    /// The stage graph of a job.
    Graph {
        /// The job file (TOML).
        job: PathBuf,
        /// Output format.
        #[arg(long, value_enum, default_value_t = GraphFormat::Dot)]
        format: GraphFormat,
    },
    /// Write a stage's artifact in formats other tools open (runs what is needed).
    Export {
        /// The job file (TOML); several (with `--stage execute`) write each
        /// job's files into OUT/<job name>/ and a comparison OUT/report.html.
        #[arg(required = true, num_args = 1..)]
        jobs: Vec<PathBuf>,
        /// The stage whose artifact to export.
        #[arg(long, value_name = "STAGE")]
        stage: String,
        /// Output folder (created).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Sample rate of the trajectory CSV (stage `transform`), Hz.
        #[arg(long, default_value_t = 100.0, value_name = "HZ")]
        rate: f64,
    },
    /// Inspect and maintain the cache.
    Cache {
        #[command(subcommand)]
        command: CacheCommand,
    },
    /// Inspect the robot model: URDF, kinematics, IK, dynamics, speed (JSON on stdout).
    Robot {
        #[command(subcommand)]
        command: crate::robot_cmd::RobotCommand,
    },
    /// Draw the pattern, place it on the object in 3D and see the re-plan live, in a browser.
    Pad {
        /// The job file (TOML); "Save" writes the changed keys into it.
        job: PathBuf,
        /// Port on 127.0.0.1 (0: any free port; the URL is printed).
        #[arg(long, default_value_t = 8765, value_name = "P")]
        port: u16,
        /// Address to listen on; only loopback addresses are accepted.
        #[arg(long, default_value = "127.0.0.1", value_name = "ADDR")]
        bind: std::net::IpAddr,
    },
    /// Print the JSON Schema (draft-07) of the job file, or of a stage's artifact.
    Schema {
        /// A stage name: print its artifact's schema instead.
        #[arg(long, value_name = "STAGE")]
        artifact: Option<String>,
    },
}

#[derive(Subcommand, Debug)]
enum CacheCommand {
    /// Re-hash every entry; report and drop corrupt ones (exit 1 if any).
    Verify,
    /// Remove entries no job's last run uses, and stray temporary files.
    Gc,
    /// Remove every entry.
    Clean,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum GraphFormat {
    Dot,
    Json,
}

/// A failure with its exit code.
pub struct Failure {
    code: u8,
    message: String,
}

impl Failure {
    /// Exit 2: the job file or the command line is wrong.
    pub fn usage(message: impl Into<String>) -> Failure {
        Failure {
            code: 2,
            message: message.into(),
        }
    }

    /// Exit 1: a stage failed (or the command's check did, e.g. `status`).
    pub fn failed(message: impl Into<String>) -> Failure {
        Failure {
            code: 1,
            message: message.into(),
        }
    }

    /// Exit 3: the environment is not usable: the cache folder (read-only,
    /// a file, not a robodraw cache, locked too long, an I/O error) or an
    /// output folder. Nothing is wrong with the job; rerunning elsewhere
    /// or after fixing the folder will work, which scripts want to know.
    pub fn environment(message: impl Into<String>) -> Failure {
        Failure {
            code: 3,
            message: message.into(),
        }
    }
}

impl From<Diagnostic> for Failure {
    fn from(d: Diagnostic) -> Failure {
        Failure::usage(d.to_string().trim_end().to_string())
    }
}

impl From<robodraw::pipeline::EngineError> for Failure {
    fn from(e: robodraw::pipeline::EngineError) -> Failure {
        match e {
            robodraw::pipeline::EngineError::UnknownStage(..) => {
                Failure::usage(format!("error: {e}"))
            }
            robodraw::pipeline::EngineError::Cache(e) => e.into(),
            other => Failure::failed(format!("error: {other}")),
        }
    }
}

impl From<robodraw::cache::CacheError> for Failure {
    fn from(e: robodraw::cache::CacheError) -> Failure {
        Failure::environment(format!("error: {e}"))
    }
}

/// Entry point: parse, dispatch, map to an exit code.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    let cache = cli
        .cache
        .clone()
        .or_else(|| std::env::var_os("ROBODRAW_CACHE").map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from("cache"));
    let json = matches!(
        cli.command,
        Command::Run { json: true, .. }
            | Command::Plan { json: true, .. }
            | Command::Status { json: true, .. }
    );
    match dispatch(cli.command, &cache) {
        Ok(code) => ExitCode::from(code),
        Err(f) => {
            // Every failure is cut here: messages quote values from the job.
            let message = robodraw::diag::printable(&f.message);
            eprintln!("{message}");
            if json {
                // A JSON consumer learns why nothing ran, not only the exit code.
                println!(
                    "{}",
                    serde_json::json!({"type": "done", "ok": false, "exit": f.code, "error": message})
                );
            }
            ExitCode::from(f.code)
        }
    }
}

fn dispatch(command: Command, cache: &std::path::Path) -> Result<u8, Failure> {
    match command {
        Command::Run {
            job,
            until,
            force,
            json,
            lock_timeout,
            live,
            live_addr,
            live_port,
            live_speed,
        } => {
            let live = live
                .then_some(robodraw::live::LiveOptions {
                    addr: live_addr,
                    port: live_port,
                    speed: live_speed,
                })
                .map(|o| o.validate().map(|()| o))
                .transpose()
                .map_err(|e| Failure::usage(format!("error: {e}")))?;
            let job = JobFile::load(&job)?;
            let opts = run_cmd::RunArgs {
                until: until.as_deref(),
                force: &force,
                json,
                lock_timeout: Duration::from_secs_f64(lock_timeout.max(0.0)),
                live,
            };
            run_cmd::run(&job, cache, &opts)
        }
        Command::Plan { job, until, json } => {
            run_cmd::plan(&JobFile::load(&job)?, cache, until.as_deref(), json)
        }
        Command::Status { job, json } => run_cmd::status(&JobFile::load(&job)?, cache, json),
        Command::Graph { job, format } => {
            graph_cmd::graph(&JobFile::load(&job)?, matches!(format, GraphFormat::Json))
        }
        Command::Export {
            jobs,
            stage,
            out,
            rate,
        } => {
            if !(rate > 0.0 && rate.is_finite()) {
                return Err(Failure::usage(format!(
                    "error: --rate must be a positive number of Hz, got {rate}"
                )));
            }
            let options = robodraw::pipeline::ExportOptions { rate_hz: rate };
            match jobs.as_slice() {
                [job] => export_cmd::export(&JobFile::load(job)?, cache, &stage, &out, &options),
                _ => {
                    let jobs = jobs
                        .iter()
                        .map(|j| JobFile::load(j))
                        .collect::<Result<Vec<_>, _>>()?;
                    export_cmd::export_compare(&jobs, cache, &stage, &out, &options)
                }
            }
        }
        Command::Cache { command } => match command {
            CacheCommand::Verify => cache_cmd::verify(cache),
            CacheCommand::Gc => cache_cmd::gc(cache),
            CacheCommand::Clean => cache_cmd::clean(cache),
        },
        Command::Robot { command } => crate::robot_cmd::run(&command)
            .map(|()| 0)
            .map_err(|e| Failure::usage(format!("error: {e:#}"))),
        Command::Pad { job, port, bind } => crate::pad::serve(crate::pad::PadOptions {
            job,
            cache: cache.to_path_buf(),
            bind,
            port,
        }),
        Command::Schema { artifact } => {
            let schema = match artifact {
                None => robodraw::schema::job_schema(),
                Some(stage) => robodraw::schema::artifact_schema(&stage)
                    .ok_or_else(|| Failure::usage(format!("error: no stage named `{stage}`")))?,
            };
            println!(
                "{}",
                serde_json::to_string_pretty(&schema).expect("schemas serialise")
            );
            Ok(0)
        }
    }
}
