//! The resolved study: the study text and every file it depends on (base scenario, robot,
//! identification report), read once and stored in the output directory (`resolved/`), so
//! that resume, merge and report never look at the original paths; and its fingerprint.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::files::{io_err, sha256_hex, write_atomic, StudyError};
use crate::config::{read_config, ConfigError};
use crate::run::scenario_base::compose;

/// The inputs of a study, as text.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    pub study: String,
    /// The base scenario (None: the embedded paper setup).
    pub base: Option<String>,
    /// The robot file (the embedded one when none was given).
    pub robot: String,
    /// The identification report of `robot_from`.
    pub robot_from: Option<String>,
}

/// Files of `resolved/` and what each holds.
pub const FILES: [&str; 4] = ["study.toml", "base.toml", "robot.toml", "robot_from.json"];

impl Resolved {
    /// Reads a study file and the files it names (relative to it); `robot` is the robot file
    /// given on the command line, the embedded one if None.
    pub fn read_inputs(path: &Path, robot: Option<&Path>) -> Result<Self, ConfigError> {
        let study = read_config(path)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        // Only the two path keys are needed here; the full check is Study::from_resolved.
        #[derive(Deserialize)]
        struct Paths {
            base: Option<String>,
            robot_from: Option<String>,
        }
        let origin = path.display().to_string();
        let value: toml::Table =
            toml::from_str(&study).map_err(|e| ConfigError::parse(&origin, &study, &e))?;
        let paths: Paths = toml::Value::Table(value)
            .try_into()
            .map_err(|e: toml::de::Error| ConfigError::parse(&origin, &study, &e))?;
        let opt = |p: Option<String>| p.map(|p| read_config(&dir.join(p))).transpose();
        // A base scenario that builds on another is stored resolved: resume, merge and report
        // never read the files it names.
        let base = paths
            .base
            .map(|p| compose(&dir.join(p)).map(|c| c.text))
            .transpose()?;
        Ok(Self {
            base,
            robot_from: opt(paths.robot_from)?,
            robot: match robot {
                Some(p) => read_config(p)?,
                None => crate::robot::params::DEFAULT_ROBOT_TOML.to_string(),
            },
            study,
        })
    }

    fn texts(&self) -> [Option<&str>; 4] {
        [
            Some(&self.study),
            self.base.as_deref(),
            Some(&self.robot),
            self.robot_from.as_deref(),
        ]
    }

    /// Writes `DIR/resolved/`.
    pub fn write(&self, dir: &Path) -> Result<(), StudyError> {
        let r = dir.join("resolved");
        std::fs::create_dir_all(&r).map_err(|e| io_err(&r, e))?;
        for (name, text) in FILES.iter().zip(self.texts()) {
            match text {
                Some(t) => write_atomic(&r.join(name), t.as_bytes())?,
                None => {
                    let _ = std::fs::remove_file(r.join(name));
                }
            }
        }
        Ok(())
    }

    /// Reads `DIR/resolved/` back.
    pub fn read(dir: &Path) -> Result<Self, StudyError> {
        let r = dir.join("resolved");
        let get = |name: &str| -> Result<Option<String>, StudyError> {
            let p = r.join(name);
            match std::fs::read_to_string(&p) {
                Ok(t) => Ok(Some(t)),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
                Err(e) => Err(io_err(&p, e)),
            }
        };
        let need = |name: &str| -> Result<String, StudyError> {
            get(name)?.ok_or_else(|| StudyError::NotStudyDir {
                dir: dir.to_path_buf(),
                file: format!("resolved/{name}"),
            })
        };
        Ok(Self {
            study: need(FILES[0])?,
            base: get(FILES[1])?,
            robot: need(FILES[2])?,
            robot_from: get(FILES[3])?,
        })
    }
}

/// Version of the row and table format; raised when a row's meaning changes.
const STUDY_FORMAT: u32 = 2;

/// The code's identity: the crate version, the format, and a hash of the embedded model and
/// defaults, which change with the code that gives results their meaning.
pub fn binary_version() -> String {
    let embedded = format!(
        "{}\n{}\n{STUDY_FORMAT}",
        crate::robot::params::DEFAULT_ROBOT_TOML,
        crate::run::scenario::DEFAULT_SCENARIO_TOML,
    );
    format!(
        "{}+{}",
        env!("CARGO_PKG_VERSION"),
        &sha256_hex(&embedded)[..12]
    )
}

/// What a study directory's results depend on, each part hashed, and its shard.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Fingerprint {
    pub binary: String,
    pub study: String,
    pub base: String,
    pub robot: String,
    pub robot_from: String,
}

impl Fingerprint {
    pub fn of(r: &Resolved) -> Self {
        let h = |t: Option<&str>| t.map(sha256_hex).unwrap_or_else(|| "none".into());
        let [s, b, ro, rf] = r.texts();
        Self {
            binary: binary_version(),
            study: h(s),
            base: h(b),
            robot: h(ro),
            robot_from: h(rf),
        }
    }

    /// The first part that differs, as "the base scenario changed (abc... != def...)".
    pub fn difference(&self, new: &Self) -> Option<String> {
        let parts = [
            ("the binary", &self.binary, &new.binary),
            ("the study file", &self.study, &new.study),
            ("the base scenario", &self.base, &new.base),
            ("the robot file", &self.robot, &new.robot),
            ("the robot_from report", &self.robot_from, &new.robot_from),
        ];
        parts.iter().find(|(_, a, b)| a != b).map(|(what, a, b)| {
            let short = |s: &str| s.chars().take(16).collect::<String>();
            format!("{what} changed ({} != {})", short(a), short(b))
        })
    }
}

/// `DIR/study.json`: the fingerprint and the shard the directory holds.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct DirMeta {
    pub fingerprint: Fingerprint,
    /// `I/N`.
    pub shard: String,
}

impl DirMeta {
    pub fn path(dir: &Path) -> std::path::PathBuf {
        dir.join("study.json")
    }

    /// None when the directory holds no study (yet).
    pub fn read(dir: &Path) -> Result<Option<Self>, StudyError> {
        let p = Self::path(dir);
        match std::fs::read(&p) {
            Ok(b) => serde_json::from_slice(&b)
                .map(Some)
                .map_err(|e| io_err(&p, format!("damaged study metadata: {e}"))),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(io_err(&p, e)),
        }
    }

    pub fn write(&self, dir: &Path) -> Result<(), StudyError> {
        let json = serde_json::to_vec_pretty(self).expect("serialises");
        write_atomic(&Self::path(dir), &json)
    }
}

/// Refuses a directory that holds files but no study (only the lock file may be there).
pub fn refuse_foreign(dir: &Path, advice: &str) -> Result<(), StudyError> {
    let foreign = std::fs::read_dir(dir)
        .map_err(|e| io_err(dir, e))?
        .flatten()
        .any(|e| e.file_name() != "study.lock");
    if foreign {
        return Err(StudyError::Foreign {
            dir: dir.to_path_buf(),
            advice: advice.to_string(),
        });
    }
    Ok(())
}
