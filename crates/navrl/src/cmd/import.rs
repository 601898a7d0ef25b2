//! `navrl import-cfg CONFIG.cfg [-o OUT.toml]`: the report's INI config to navrl TOML (see
//! [`navrl_runner::import_cfg`] for the key mapping). Without `-o` the TOML goes to stdout.

use anyhow::Context as _;
use clap::Args;
use navrl_runner::CliError;
use navrl_runner::import_cfg;
use navrl_runner::metrics::write_atomic;
use std::path::PathBuf;

/// Arguments of `navrl import-cfg`.
#[derive(Debug, Args)]
pub struct ImportArgs {
    /// The INI file (the report's Listing 1 format).
    pub input: PathBuf,
    /// Where to write the TOML (default: print it).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

/// Runs `navrl import-cfg`.
pub fn run(args: &ImportArgs) -> Result<(), CliError> {
    let text = std::fs::read_to_string(&args.input).map_err(|e| {
        CliError::input(anyhow::anyhow!(
            "{}: cannot read: {e}",
            args.input.display()
        ))
    })?;
    let converted = import_cfg::convert(&text, &args.input).map_err(CliError::input)?;
    let toml = import_cfg::to_toml(&converted, &args.input);
    // The output must be a config navrl accepts (a check on the converter itself).
    navrl_runner::config::Config::parse(&toml, std::path::Path::new("<converted config>"))
        .map_err(|e| anyhow::anyhow!("the converted config does not parse: {e}"))?;
    match &args.output {
        Some(out) => {
            write_atomic(out, toml.as_bytes())
                .with_context(|| format!("writing {}", out.display()))?;
            eprintln!("wrote {}", out.display());
        }
        None => print!("{toml}"),
    }
    Ok(())
}
