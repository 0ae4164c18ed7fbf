//! `asv security`: an SROS2 keystore for the node set, made here (no download, no ROS install).

use anyhow::{Result, bail};
use asv_runtime::security;
use clap::{Args, Subcommand};
use std::path::PathBuf;

#[derive(Args)]
pub struct SecurityArgs {
    #[command(subcommand)]
    command: SecurityCommand,
}

#[derive(Subcommand)]
enum SecurityCommand {
    /// Make a keystore in DIR: one CA (ECDSA P-256; identity and permissions) and the signed
    /// governance (authenticated participants only; discovery and data encrypted).
    CreateKeystore { dir: PathBuf },
    /// Make enclaves in the keystore DIR, each with its key, its certificate and its signed
    /// permissions: NAME is `<namespace>/<node>` (the node's own topics and parameter services
    /// only) or `<namespace>/operator` (the `asv` commands: every topic and service).
    CreateEnclave {
        dir: PathBuf,
        #[arg(required = true)]
        names: Vec<String>,
    },
}

pub fn run(args: SecurityArgs) -> Result<()> {
    match args.command {
        SecurityCommand::CreateKeystore { dir } => {
            security::create_keystore(&dir)?;
            println!(
                "keystore in {} (its CA key is private/ca.key.pem: keep it off the vessel)",
                dir.display()
            );
        }
        SecurityCommand::CreateEnclave { dir, names } => {
            if !dir.join("public/ca.cert.pem").is_file() {
                bail!(
                    "{} is not a keystore (no public/ca.cert.pem): make one with `asv security create-keystore {}`",
                    dir.display(),
                    dir.display()
                );
            }
            for name in names {
                let at = security::create_enclave(&dir, &name)?;
                println!("enclave {name} in {}", at.display());
            }
        }
    }
    Ok(())
}
