//! Shared runtime of the ASV nodes. Today: parameter files and validation. The node-set issue adds
//! the DDS participant (domain from `ROS_DOMAIN_ID`, discovery range), the spinner, sim time,
//! shutdown and recording here, so that nodes never repeat that code.

pub mod params;

pub use params::{InvalidParam, NodeParams, ParamsError};

use std::path::PathBuf;
use std::process::ExitCode;

/// Entry point shared by the node executables: `NODE [--ros-args] [--params-file FILE]
/// [--print-params]`. It loads and validates the node's parameters (defaults when no file is
/// given) and, with `--print-params`, prints them as a ROS 2 parameter file. Until the node set
/// is wired to DDS, running a node without `--print-params` says so and exits with status 2.
pub fn node_main<P: NodeParams>() -> ExitCode {
    let mut params_file: Option<PathBuf> = None;
    let mut print = false;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--ros-args" => {}
            "--params-file" => match args.next() {
                Some(file) => params_file = Some(file.into()),
                None => {
                    eprintln!("{}: --params-file needs a file", P::NODE);
                    return ExitCode::from(2);
                }
            },
            "--print-params" => print = true,
            other => {
                eprintln!(
                    "{}: unknown argument `{other}` (usage: {} [--params-file FILE] [--print-params])",
                    P::NODE,
                    P::NODE
                );
                return ExitCode::from(2);
            }
        }
    }
    let params = match &params_file {
        Some(path) => params::load_file::<P>(path),
        None => P::default()
            .validate()
            .map(|()| P::default())
            .map_err(|source| ParamsError::Invalid {
                source_name: "defaults".into(),
                source,
            }),
    };
    let params = match params {
        Ok(p) => p,
        Err(err) => {
            eprintln!("{}: {err}", P::NODE);
            return ExitCode::FAILURE;
        }
    };
    if print {
        match params::to_yaml(&params) {
            Ok(text) => {
                print!("{text}");
                ExitCode::SUCCESS
            }
            Err(err) => {
                eprintln!("{}: cannot render parameters: {err}", P::NODE);
                ExitCode::FAILURE
            }
        }
    } else {
        eprintln!(
            "{}: parameters are valid; this node is not wired to DDS yet (the node-set issue), \
             so it has nothing to run. Use --print-params to check a parameter file.",
            P::NODE
        );
        ExitCode::from(2)
    }
}
