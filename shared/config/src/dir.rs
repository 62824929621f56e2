//! Where configuration files come from: the configuration directory and the built-in copies.
//!
//! Every default path of every command is *logical*: a relative path whose first component is
//! `config` (`config/robot.toml`, `config/scenarios/stairs.toml`). [`load`](crate::load)
//! reads such a path from the configuration directory, chosen once per process, the first of:
//!
//! 1. `--config-dir DIR` (the `proprio` binary calls [`choose`] with it);
//! 2. `$PROPRIO_CONFIG_DIR`;
//! 3. `./config`, when it holds a `robot.toml` (the repository's own, for developers);
//! 4. [`SYSTEM_DIR`] (`/etc/proprio`), when it holds a `robot.toml`;
//! 5. the copies of the repository's `config/` compiled into the binary ([`BUILT_IN`]).
//!
//! A chosen directory is used whole: a file it lacks is an error naming the file and the
//! directory's origin, never a silent mix of two sets. Any other path (absolute, `./x.toml`,
//! `my/robot.toml`) is read as given.

use crate::ConfigError;
use std::fmt;
use std::path::{Component, Path, PathBuf};
use std::sync::OnceLock;

/// The system-wide configuration directory.
pub const SYSTEM_DIR: &str = "/etc/proprio";

/// The environment variable naming a configuration directory.
pub const ENV_VAR: &str = "PROPRIO_CONFIG_DIR";

/// The file whose presence makes `./config` or [`SYSTEM_DIR`] a configuration directory.
const MARKER: &str = "robot.toml";

/// The repository's `config/` as compiled into the binary: `(path under config/, text)`.
pub const BUILT_IN: &[(&str, &str)] = &[
    ("robot.toml", include_str!("../../../config/robot.toml")),
    ("gateway.toml", include_str!("../../../config/gateway.toml")),
    ("observer.toml", include_str!("../../../config/observer.toml")),
    ("gait.toml", include_str!("../../../config/gait.toml")),
    ("sysid.toml", include_str!("../../../config/sysid.toml")),
    ("scenarios/stairs.toml", include_str!("../../../config/scenarios/stairs.toml")),
    (
        "scenarios/stairs-obstacle.toml",
        include_str!("../../../config/scenarios/stairs-obstacle.toml"),
    ),
    ("scenarios/flat.toml", include_str!("../../../config/scenarios/flat.toml")),
    ("scenarios/free-swing.toml", include_str!("../../../config/scenarios/free-swing.toml")),
    (
        "scenarios/free-swing-ramp.toml",
        include_str!("../../../config/scenarios/free-swing-ramp.toml"),
    ),
    ("survey/default.toml", include_str!("../../../config/survey/default.toml")),
    (
        "survey/risers-above-reach.toml",
        include_str!("../../../config/survey/risers-above-reach.toml"),
    ),
    ("survey/unseen-rises.toml", include_str!("../../../config/survey/unseen-rises.toml")),
];

/// How the configuration directory was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Origin {
    /// `--config-dir`.
    Flag,
    /// `$PROPRIO_CONFIG_DIR`.
    Env,
    /// `./config` of the working directory.
    WorkingDir,
    /// [`SYSTEM_DIR`].
    System,
    /// No directory: the copies compiled into the binary.
    BuiltIn,
}

/// The configuration directory of this process.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConfigDir {
    /// `None` for the built-in copies.
    pub dir: Option<PathBuf>,
    pub origin: Origin,
}

impl fmt::Display for ConfigDir {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let dir = self.dir.as_deref().map(Path::display);
        match (self.origin, dir) {
            (Origin::Flag, Some(d)) => write!(f, "{d} (from --config-dir)"),
            (Origin::Env, Some(d)) => write!(f, "{d} (from ${ENV_VAR})"),
            (Origin::WorkingDir, Some(d)) => write!(f, "{d} (./config of the working directory)"),
            (Origin::System, Some(d)) => write!(f, "{d} (the system directory)"),
            _ => write!(
                f,
                "the built-in copies (no --config-dir, no ${ENV_VAR}, no ./config/{MARKER}, no \
                 {SYSTEM_DIR}/{MARKER})"
            ),
        }
    }
}

/// Where one file is read from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// A file on disk.
    File(PathBuf),
    /// A built-in copy: its name (shown as `<built-in>/NAME`) and text.
    BuiltIn { name: &'static str, text: &'static str },
}

impl Source {
    /// The path messages name: the file, or `<built-in>/NAME`.
    pub fn shown(&self) -> PathBuf {
        match self {
            Self::File(p) => p.clone(),
            Self::BuiltIn { name, .. } => Path::new("<built-in>").join(name),
        }
    }
}

static CHOSEN: OnceLock<ConfigDir> = OnceLock::new();

/// Why a configuration directory given explicitly cannot be used.
#[derive(Debug, thiserror::Error)]
#[error("{given} = {dir}: {reason}")]
pub struct DirError {
    /// `--config-dir` or `$PROPRIO_CONFIG_DIR`.
    pub given: String,
    pub dir: String,
    pub reason: String,
}

/// Chooses this process's configuration directory: `flag` (`--config-dir`), else the
/// environment, `./config`, [`SYSTEM_DIR`] or the built-in copies (module docs). Only the
/// first call decides; later calls return that choice. An explicit directory that is not one
/// is an error naming where it was given.
pub fn choose(flag: Option<&Path>) -> Result<&'static ConfigDir, DirError> {
    if let Some(chosen) = CHOSEN.get() {
        return Ok(chosen);
    }
    let env = std::env::var_os(ENV_VAR).filter(|v| !v.is_empty()).map(PathBuf::from);
    let found = find(flag, env.as_deref(), Path::new("config"), Path::new(SYSTEM_DIR))?;
    Ok(CHOSEN.get_or_init(|| found))
}

/// This process's configuration directory ([`choose`] without a flag, if nobody chose yet).
/// An unusable `$PROPRIO_CONFIG_DIR` is an error.
pub fn chosen() -> Result<&'static ConfigDir, DirError> {
    choose(None)
}

/// The choice of the module docs from its inputs: `flag`, `env`, the working directory's
/// `config` and the system directory `system`.
pub fn find(
    flag: Option<&Path>,
    env: Option<&Path>,
    working: &Path,
    system: &Path,
) -> Result<ConfigDir, DirError> {
    for (given, origin, dir) in [("--config-dir", Origin::Flag, flag), (ENV_VAR, Origin::Env, env)]
    {
        let Some(dir) = dir else { continue };
        let fail = |reason: String| DirError {
            given: if origin == Origin::Env { format!("${given}") } else { given.to_owned() },
            dir: dir.display().to_string(),
            reason,
        };
        match std::fs::metadata(dir) {
            Ok(m) if m.is_dir() => {}
            Ok(_) => return Err(fail("not a directory".into())),
            Err(e) => return Err(fail(format!("cannot use it: {e}"))),
        }
        let dir = std::path::absolute(dir).map_err(|e| fail(format!("cannot use it: {e}")))?;
        return Ok(ConfigDir { dir: Some(dir), origin });
    }
    for (origin, dir) in [(Origin::WorkingDir, working), (Origin::System, system)] {
        if dir.join(MARKER).is_file() {
            let dir = std::path::absolute(dir).unwrap_or_else(|_| dir.to_owned());
            return Ok(ConfigDir { dir: Some(dir), origin });
        }
    }
    Ok(ConfigDir { dir: None, origin: Origin::BuiltIn })
}

/// The part of `path` under `config/` if it is a logical path (module docs), else `None`.
pub fn logical(path: &Path) -> Option<PathBuf> {
    let mut parts = path.components();
    match parts.next() {
        Some(Component::Normal(first)) if first == "config" => {}
        _ => return None,
    }
    let rest: PathBuf = parts.collect();
    let plain = rest.components().all(|c| matches!(c, Component::Normal(_)));
    (plain && !rest.as_os_str().is_empty()).then_some(rest)
}

impl ConfigDir {
    /// Where `path` is read from under this directory: a logical path from the directory (or
    /// the built-in copy), any other path as given.
    pub fn source(&self, path: &Path) -> Result<Source, ConfigError> {
        let Some(rest) = logical(path) else { return Ok(Source::File(path.to_owned())) };
        match &self.dir {
            Some(dir) => Ok(Source::File(dir.join(rest))),
            None => {
                let name = rest.to_str().unwrap_or_default();
                BUILT_IN
                    .iter()
                    .find(|(n, _)| *n == name)
                    .map(|&(name, text)| Source::BuiltIn { name, text })
                    .ok_or_else(|| ConfigError::NotBuiltIn {
                        file: path.to_owned(),
                        known: BUILT_IN.iter().map(|(n, _)| format!("config/{n}")).collect(),
                    })
            }
        }
    }

    /// Reads `path` ([`ConfigDir::source`]): its text and the path messages name.
    pub fn read(
        &self,
        path: &Path,
    ) -> Result<(PathBuf, std::borrow::Cow<'static, str>), ConfigError> {
        match self.source(path)? {
            Source::BuiltIn { name, text } => {
                Ok((Source::BuiltIn { name, text }.shown(), text.into()))
            }
            Source::File(file) => match std::fs::read_to_string(&file) {
                Ok(text) => Ok((file, text.into())),
                Err(error) if logical(path).is_some() => {
                    Err(ConfigError::InDir { file, dir: self.to_string(), error })
                }
                Err(error) => Err(ConfigError::Io { file, error }),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("proprio-config-dir-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn logical_paths_are_those_under_config() {
        assert_eq!(logical(Path::new("config/robot.toml")), Some("robot.toml".into()));
        assert_eq!(
            logical(Path::new("config/scenarios/stairs.toml")),
            Some("scenarios/stairs.toml".into())
        );
        for other in [
            "./config/robot.toml",
            "/etc/proprio/robot.toml",
            "robot.toml",
            "config",
            "config/../robot.toml",
            "my/config/robot.toml",
        ] {
            assert_eq!(logical(Path::new(other)), None, "{other}");
        }
    }

    #[test]
    fn the_order_is_flag_env_working_system_built_in() {
        let root = scratch("order");
        let [flag, env, working, system] =
            ["flag", "env", "working", "system"].map(|d| root.join(d));
        for d in [&flag, &env, &working, &system] {
            std::fs::create_dir_all(d).unwrap();
            std::fs::write(d.join(MARKER), "").unwrap();
        }
        let pick = |f: Option<&Path>, e: Option<&Path>| find(f, e, &working, &system).unwrap();
        assert_eq!(pick(Some(&flag), Some(&env)).origin, Origin::Flag);
        assert_eq!(pick(Some(&flag), Some(&env)).dir.as_deref(), Some(flag.as_path()));
        assert_eq!(pick(None, Some(&env)).origin, Origin::Env);
        assert_eq!(pick(None, None).origin, Origin::WorkingDir);
        std::fs::remove_file(working.join(MARKER)).unwrap();
        assert_eq!(pick(None, None).origin, Origin::System);
        std::fs::remove_file(system.join(MARKER)).unwrap();
        let built_in = pick(None, None);
        assert_eq!(built_in, ConfigDir { dir: None, origin: Origin::BuiltIn });
        assert!(built_in.to_string().contains("built-in"), "{built_in}");
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn an_explicit_directory_must_exist() {
        let root = scratch("explicit");
        let missing = root.join("nope");
        let err = find(Some(&missing), None, &root, &root).unwrap_err().to_string();
        assert!(err.starts_with("--config-dir = ") && err.contains("nope: cannot use it"), "{err}");
        let file = root.join("file");
        std::fs::write(&file, "").unwrap();
        let err = find(None, Some(&file), &root, &root).unwrap_err().to_string();
        assert!(err.starts_with("$PROPRIO_CONFIG_DIR = ") && err.ends_with("not a directory"));
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn a_file_missing_from_the_chosen_directory_names_it_and_the_directory() {
        let root = scratch("missing");
        let dir = ConfigDir { dir: Some(root.clone()), origin: Origin::Env };
        let err = dir.read(Path::new("config/gait.toml")).unwrap_err().to_string();
        let file = root.join("gait.toml");
        assert!(err.starts_with(&format!("{}: cannot read", file.display())), "{err}");
        assert!(err.contains("from $PROPRIO_CONFIG_DIR") && err.contains("config dump"), "{err}");
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn built_in_copies_are_the_repository_files() {
        let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config");
        let mut on_disk = Vec::new();
        let mut stack = vec![repo.clone()];
        while let Some(d) = stack.pop() {
            for entry in std::fs::read_dir(&d).unwrap() {
                let p = entry.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                } else if p.extension().is_some_and(|e| e == "toml") {
                    on_disk.push(p.strip_prefix(&repo).unwrap().to_str().unwrap().to_owned());
                }
            }
        }
        on_disk.sort();
        let mut built_in: Vec<String> = BUILT_IN.iter().map(|(n, _)| n.to_string()).collect();
        built_in.sort();
        assert_eq!(built_in, on_disk, "every file of config/ is built in, and only those");
        let dir = ConfigDir { dir: None, origin: Origin::BuiltIn };
        let (shown, text) = dir.read(Path::new("config/scenarios/stairs.toml")).unwrap();
        assert_eq!(shown, Path::new("<built-in>/scenarios/stairs.toml"));
        assert_eq!(text, std::fs::read_to_string(repo.join("scenarios/stairs.toml")).unwrap());
        let err = dir.read(Path::new("config/scenarios/moon.toml")).unwrap_err().to_string();
        assert!(
            err.contains("config/scenarios/moon.toml")
                && err.contains("config/scenarios/flat.toml")
        );
    }
}
