//! `asv`: the operator's command line of the ASV oil-spill mapping stack (thin commands over the
//! node cores and the runtime).

mod cli;
mod plot;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "asv",
    version,
    about = "Autonomy stack for ASVs that map oil spills"
)]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Generate one oil-spill scenario and write its ground-truth field (.npy) and/or picture (.png).
    Scenario(cli::scenario::ScenarioArgs),
    /// Generate a dataset of scenarios plus observation masks for training (numpy-readable).
    Dataset(cli::dataset::DatasetArgs),
    /// Run one mission in process (simulator, sensor, field model, planner) with metrics and PNGs.
    Mission(cli::mission::MissionArgs),
    /// The paper's experiment: every (model, policy) pair over held-out scenarios, tables and figures.
    Eval(cli::eval::EvalArgs),
    /// Run one mission through the four node processes over DDS (ROS 2), with metrics and latencies.
    Launch(cli::launch::LaunchArgs),
    /// Set, get or list a running node's ROS 2 parameters (rcl_interfaces services, like `ros2 param`).
    Param(cli::param::ParamArgs),
    /// List, echo or time the topics of a running node set (like `ros2 topic`).
    Topic(cli::topic::TopicArgs),
    /// What a recorded bag holds, or rebuild one whose writer died (like `ros2 bag info`).
    Bag(cli::bag::BagArgs),
    /// Record every topic of a running node set into a bag until SIGINT (like `ros2 bag record`).
    Record(cli::bag::RecordArgs),
    /// Publish a bag's messages onto DDS with their recorded timing (like `ros2 bag play`).
    Replay(cli::bag::ReplayArgs),
    /// Re-run the field estimator and the planner in process on a recorded run (reproduce it, or
    /// what if another model or planner had been used).
    Reevaluate(cli::reevaluate::ReevaluateArgs),
    /// A recorded run's final map as a GeoTIFF and its spill extent, track and readings as GeoJSON.
    Export(cli::export::ExportArgs),
    /// Calibration of the field models' uncertainty on validation scenarios (table + reliability PNG).
    Calibrate(cli::calibrate::CalibrateArgs),
    /// Train the Deep Ensemble's members on a dataset (resumable; members can run in parallel).
    Train(cli::train::TrainArgs),
    /// ROS 2 security (SROS2): make a keystore and the enclaves of the nodes (like `ros2 security`).
    Security(cli::security::SecurityArgs),
}

fn main() -> ExitCode {
    asv_runtime::init_logging();
    let args = Args::parse();
    let result = match args.command {
        Command::Scenario(a) => cli::scenario::run(a),
        Command::Dataset(a) => cli::dataset::run(a),
        Command::Train(a) => cli::train::run(a),
        Command::Mission(a) => cli::mission::run(a),
        Command::Eval(a) => cli::eval::run(a),
        Command::Launch(a) => cli::launch::run(a),
        Command::Param(a) => cli::param::run(a),
        Command::Topic(a) => cli::topic::run(a),
        Command::Bag(a) => cli::bag::run(a),
        Command::Calibrate(a) => cli::calibrate::run(a),
        Command::Replay(a) => cli::bag::replay(a),
        Command::Reevaluate(a) => cli::reevaluate::run(a),
        Command::Export(a) => cli::export::run(a),
        Command::Record(a) => cli::bag::record(a),
        Command::Security(a) => cli::security::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}
