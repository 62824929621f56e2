//! `proprio config`: where the configuration comes from (`show`) and a copy of the defaults
//! to edit (`dump DIR`). The choice itself is `proprio_config::dir`.

use anyhow::{bail, Context};
use proprio_config::dir::{self, ConfigDir, Source, BUILT_IN};
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(clap::Subcommand, Debug)]
pub enum ConfigCommand {
    /// Print the configuration directory in use, why, and the file each default path reads.
    Show,
    /// Write the built-in default configuration into DIR for editing (then use it with
    /// --config-dir DIR, $PROPRIO_CONFIG_DIR or as /etc/proprio).
    Dump {
        /// The directory to write (made if missing).
        dir: PathBuf,
        /// Overwrite files that exist (by default an existing file is refused and nothing is
        /// written).
        #[arg(long)]
        force: bool,
    },
}

/// Chooses the process's configuration directory from `--config-dir` (before any file is
/// read) and hands the choice to the children a supervisor starts.
pub fn choose(flag: Option<&Path>) -> anyhow::Result<&'static ConfigDir> {
    let chosen = dir::choose(flag)?;
    if chosen.origin == dir::Origin::Flag {
        if let Some(d) = &chosen.dir {
            // Before any thread exists (called first thing in main): the children of
            // `proprio sim` / `run` inherit the environment and so read the same directory.
            std::env::set_var(dir::ENV_VAR, d);
        }
    }
    Ok(chosen)
}

pub fn run(command: &ConfigCommand, chosen: &ConfigDir) -> anyhow::Result<()> {
    match command {
        ConfigCommand::Show => show(chosen),
        ConfigCommand::Dump { dir, force } => dump(dir, *force),
    }
}

fn show(chosen: &ConfigDir) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    writeln!(out, "configuration: {chosen}")?;
    for (name, _) in BUILT_IN {
        let logical = Path::new("config").join(name);
        let shown = match chosen.source(&logical)? {
            Source::File(f) if !f.is_file() => format!("{} (missing)", f.display()),
            s => s.shown().display().to_string(),
        };
        writeln!(out, "  {:<40} {shown}", logical.display())?;
    }
    Ok(())
}

fn dump(dir: &Path, force: bool) -> anyhow::Result<()> {
    let targets: Vec<(PathBuf, &str)> =
        BUILT_IN.iter().map(|(name, text)| (dir.join(name), *text)).collect();
    if !force {
        let existing: Vec<String> = targets
            .iter()
            .filter(|(p, _)| p.exists())
            .map(|(p, _)| p.display().to_string())
            .collect();
        if !existing.is_empty() {
            bail!(
                "{} already holds {}: nothing written (--force overwrites)",
                dir.display(),
                existing.join(", ")
            );
        }
    }
    let mut out = std::io::stdout().lock();
    for (path, text) in &targets {
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("cannot make {}", parent.display()))?;
        }
        std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))?;
        writeln!(out, "wrote {}", path.display())?;
    }
    writeln!(out, "use it with: proprio --config-dir {} <command>", dir.display())?;
    Ok(())
}
