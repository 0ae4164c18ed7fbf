//! `asv param set|get|list NODE ...`: our stand-in for `ros2 param` (not installed here), over
//! the runtime's client of the standard parameter services ([`asv_runtime::param_client`]).

use anyhow::{Context, Result};
use asv_runtime::param_client::{Access, ParamClient, parse_value, show};
use clap::{Args, Subcommand};
use std::time::Duration;

#[derive(Args)]
pub struct ParamArgs {
    #[command(subcommand)]
    command: ParamCommand,
    /// Seconds to wait for the node's parameter services.
    #[arg(long, global = true, default_value_t = 10.0)]
    timeout_s: f64,
}

#[derive(Subcommand)]
enum ParamCommand {
    /// Set a parameter: `asv param set /asv/planner algorithm mcts` (the value is YAML: 3, 3.0,
    /// true, text, [1.0, 2.0]; an integer given for a floating-point parameter is taken as one).
    Set {
        node: String,
        name: String,
        value: String,
    },
    /// Print a parameter's value.
    Get { node: String, name: String },
    /// List a node's parameters.
    List { node: String },
}

pub fn run(args: ParamArgs) -> Result<()> {
    let runtime = asv_runtime::client::runtime().context("cannot start the async runtime")?;
    runtime.block_on(param(args))
}

async fn param(args: ParamArgs) -> Result<()> {
    let context = asv_runtime::client::context()?;
    let node = asv_runtime::client::node(&context, "/", "asv_param_client")?;
    let timeout = Duration::from_secs_f64(args.timeout_s);
    match args.command {
        ParamCommand::List { node: target } => {
            for n in ParamClient::new(node, &target, Access::List, timeout)?
                .list()
                .await?
            {
                println!("  {n}");
            }
        }
        ParamCommand::Get { node: target, name } => {
            let v = ParamClient::new(node, &target, Access::Get, timeout)?
                .get(&name)
                .await?;
            println!("{}", show(&v));
        }
        ParamCommand::Set {
            node: target,
            name,
            value,
        } => {
            let client = ParamClient::new(node, &target, Access::Set, timeout)?;
            let value = parse_value(&value, &client.get(&name).await?)?;
            client.set(&name, value.clone()).await?;
            println!(
                "Set parameter successful: {target} {name} = {}",
                show(&value)
            );
        }
    }
    Ok(())
}
