//! Scenario files that build on another: `base = "other.toml"` (relative to the file) takes
//! every key of the base, and the file's own keys override it table by table (a table merges
//! key by key, any other value replaces the base's). A base may have a base; a cycle is refused.

use std::path::{Path, PathBuf};

use super::scenario::Scenario;
use crate::config::{read_config, Checker, ConfigError};

/// A scenario file with its bases resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct Composed {
    /// The scenario as TOML: the file's own text when it names no base (so a resumed study
    /// or a recording sees the same bytes as before), else the merged table.
    pub text: String,
    /// The file and its bases, the file first.
    pub files: Vec<PathBuf>,
}

impl Composed {
    /// How errors name the scenario: `a.toml`, or `a.toml (on base b.toml)`.
    pub fn origin(&self) -> String {
        let top = self.files[0].display().to_string();
        if self.files.len() == 1 {
            return top;
        }
        let bases: Vec<String> = self.files[1..]
            .iter()
            .map(|p| p.display().to_string())
            .collect();
        format!("{top} (on base {})", bases.join(", on base "))
    }
}

impl Scenario {
    /// Reads a scenario file and the bases it names (`base = "other.toml"`).
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let composed = compose(path)?;
        let mut s = Self::from_toml_str(&composed.text, &composed.origin())?;
        // The controller's robot file is named relative to the scenario file, and read now so
        // that a bad one is refused before any output exists.
        if let (Some(r), Some(dir)) = (&s.controller.robot, path.parent()) {
            let r = dir.join(r);
            if let Err(e) = crate::robot::RobotParams::load(&r) {
                let origin = path.display().to_string();
                return Err(Checker::new(&origin).invalid("controller.robot", e.to_string()));
            }
            s.controller.robot = Some(r);
        }
        Ok(s)
    }
}

/// Reads `path` and the bases it names.
pub fn compose(path: &Path) -> Result<Composed, ConfigError> {
    let mut stack = Vec::new();
    let mut files = Vec::new();
    let (table, raw) = read_layer(path, &mut stack, &mut files)?;
    let text = match raw {
        Some(text) => text,
        None => toml::to_string(&table).expect("a table serialises"),
    };
    Ok(Composed { text, files })
}

/// One file's table merged over its base's; the raw text too when it names no base.
fn read_layer(
    path: &Path,
    stack: &mut Vec<PathBuf>,
    files: &mut Vec<PathBuf>,
) -> Result<(toml::Table, Option<String>), ConfigError> {
    let origin = path.display().to_string();
    let text = read_config(path)?;
    // Keys and types of this file alone, located by line; the checks across keys come once
    // the layers are merged.
    let own: Scenario =
        toml::from_str(&text).map_err(|e| ConfigError::parse(&origin, &text, &e))?;
    let mut table: toml::Table = toml::from_str(&text).expect("parsed above");
    files.push(path.to_path_buf());
    let Some(base) = own.base else {
        return Ok((table, Some(text)));
    };
    table.remove("base");
    // Identity by canonical path: `a.toml` and `./x/../a.toml` are one file.
    let canonical = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    stack.push(canonical);
    let dir = path.parent().unwrap_or(Path::new(""));
    let base_path = dir.join(&base);
    if let Some(i) = base_path
        .canonicalize()
        .ok()
        .and_then(|c| stack.iter().position(|s| *s == c))
    {
        let mut names: Vec<String> = files[i..].iter().map(|p| p.display().to_string()).collect();
        names.push(base_path.display().to_string());
        return Err(ConfigError::Refused {
            file: origin,
            msg: format!(
                "base = \"{base}\" makes a cycle of bases ({}); a scenario may not build on itself",
                names.join(" -> ")
            ),
        });
    }
    let (mut merged, _) = read_layer(&base_path, stack, files).map_err(|e| match e {
        ConfigError::Io { source, .. } => ConfigError::Invalid {
            file: origin.clone(),
            field: "base".into(),
            msg: format!(
                "names {}, which cannot be read: {source}",
                base_path.display()
            ),
        },
        other => other,
    })?;
    stack.pop();
    // A file named in a base is relative to the base: made absolute before the layers meet
    // (the top file's own names are joined by `Scenario::load`).
    rebase_paths(&mut merged, &base_path);
    overlay(&mut merged, table);
    Ok((merged, None))
}

/// `controller.robot` of the base layer, relative to the base's directory, made absolute.
fn rebase_paths(base: &mut toml::Table, base_path: &Path) {
    let Some(toml::Value::Table(c)) = base.get_mut("controller") else {
        return;
    };
    let Some(toml::Value::String(r)) = c.get_mut("robot") else {
        return;
    };
    let base_dir = base_path.parent().unwrap_or(Path::new(""));
    let base_dir = base_dir
        .canonicalize()
        .unwrap_or_else(|_| base_dir.to_path_buf());
    *r = base_dir.join(&*r).display().to_string();
}

/// `over`'s keys replace `base`'s; tables merge key by key.
fn overlay(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => overlay(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        if let Some(d) = p.parent() {
            std::fs::create_dir_all(d).unwrap();
        }
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn a_file_overrides_its_base_table_by_table_relative_to_itself() {
        let dir = tempfile::tempdir().unwrap();
        write(
            dir.path(),
            "bases/paper_short.toml",
            "name = \"short\"\nduration = 2.0\n[mismatch]\nplatform_mass_scale = 1.2\n\
             leg_mass_scale = 1.1\n[controller]\nrobot = \"nominal.toml\"\n",
        );
        write(
            dir.path(),
            "bases/nominal.toml",
            crate::robot::params::DEFAULT_ROBOT_TOML,
        );
        let top = write(
            dir.path(),
            "run/a.toml",
            "base = \"../bases/paper_short.toml\"\nmismatch.platform_mass_scale = 1.3\n\
             [plant]\nkind = \"rapier\"\n",
        );
        let c = compose(&top).unwrap();
        assert_eq!(c.files.len(), 2);
        assert!(c.origin().contains("(on base "), "{}", c.origin());
        let s = Scenario::load(&top).unwrap();
        // The file's key wins, the base's other keys of the same table stay, and the rest is
        // the base's.
        assert_eq!(s.mismatch.platform_mass_scale, 1.3);
        assert_eq!(s.mismatch.leg_mass_scale, 1.1);
        assert_eq!(s.duration, 2.0);
        assert_eq!(s.name, "short");
        assert_eq!(s.plant.kind, crate::run::scenario::PlantKind::Rapier);
        assert_eq!(s.base, None);
        // The base's robot file is named relative to the base, not to the file.
        let robot = s.controller.robot.unwrap();
        assert!(robot.ends_with("bases/nominal.toml"), "{}", robot.display());
        assert!(robot.is_file());
        // The resolved scenario never names a base.
        let resolved = Scenario::load(&top).unwrap().to_toml();
        assert!(
            !resolved.lines().any(|l| l.starts_with("base =")),
            "{resolved}"
        );
    }

    #[test]
    fn a_file_without_base_is_read_as_written() {
        let dir = tempfile::tempdir().unwrap();
        let text = "# a comment\nduration = 2.0\n";
        let p = write(dir.path(), "s.toml", text);
        let c = compose(&p).unwrap();
        assert_eq!(c.text, text);
        assert_eq!(c.origin(), p.display().to_string());
    }

    #[test]
    fn a_chain_of_bases_resolves_and_a_cycle_is_refused_in_one_line() {
        let dir = tempfile::tempdir().unwrap();
        write(dir.path(), "c.toml", "duration = 3.0\nseed = 5\n");
        write(dir.path(), "b.toml", "base = \"c.toml\"\nduration = 2.0\n");
        let a = write(dir.path(), "a.toml", "base = \"b.toml\"\nseed = 9\n");
        let s = Scenario::load(&a).unwrap();
        assert_eq!((s.duration, s.seed), (2.0, 9));
        write(dir.path(), "c.toml", "base = \"a.toml\"\n");
        let e = Scenario::load(&a).unwrap_err().to_string();
        assert!(e.contains("cycle of bases") && !e.contains('\n'), "{e}");
        for f in ["a.toml", "b.toml", "c.toml"] {
            assert!(e.contains(f), "{e}");
        }
        let own = write(dir.path(), "self.toml", "base = \"./self.toml\"\n");
        let e = Scenario::load(&own).unwrap_err().to_string();
        assert!(e.contains("cycle of bases"), "{e}");
    }

    #[test]
    fn a_bad_base_names_the_file_and_the_key() {
        let dir = tempfile::tempdir().unwrap();
        let a = write(dir.path(), "a.toml", "base = \"missing.toml\"\n");
        let e = Scenario::load(&a).unwrap_err().to_string();
        assert!(
            e.contains("a.toml") && e.contains("`base`") && e.contains("missing.toml"),
            "{e}"
        );
        let a = write(dir.path(), "a.toml", "base = 3\n");
        let e = Scenario::load(&a).unwrap_err().to_string();
        assert!(e.contains("a.toml") && e.contains("line 1"), "{e}");
        // An unknown key in a base is named with the base's file and line.
        write(dir.path(), "b.toml", "duration = 2.0\ndurashun = 1.0\n");
        let a = write(dir.path(), "a.toml", "base = \"b.toml\"\n");
        let e = Scenario::load(&a).unwrap_err().to_string();
        assert!(e.contains("b.toml") && e.contains("durashun"), "{e}");
        // A check across keys names both files.
        write(dir.path(), "b.toml", "duration = 2.0\n");
        let a = write(
            dir.path(),
            "a.toml",
            "base = \"b.toml\"\ncontrol_period = 3.0\n",
        );
        let e = Scenario::load(&a).unwrap_err().to_string();
        assert!(
            e.contains("a.toml (on base ") && e.contains("control_period"),
            "{e}"
        );
        // Only a file can have a base.
        let e = Scenario::from_toml_str("base = \"x.toml\"\n", "<text>")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`base`"), "{e}");
    }
}
