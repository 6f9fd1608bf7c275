//! What an identification estimates (docs/identification.md, What is estimated): groups of the
//! regressor's columns. A user has the robot's CAD, so the legs are known well and the payload
//! is not; what is not estimated keeps the robot file's value and its forces are taken out of
//! the measured ones before the fit.

use std::fmt;

use super::regressor::{COULOMB, N_INERTIAL, N_PARAMS, OFFSET, VISCOUS};

/// Prior standard deviation of each limb's Coulomb force (N) and viscous coefficient (N s/m),
/// offline (`[prior]`) and online (`[estimator]`) alike: friction of a size the data decides.
pub const DEFAULT_COULOMB_STD: f64 = 20.0;
pub const DEFAULT_VISCOUS_STD: f64 = 50.0;

/// One group of parameters, named as `--estimate` and `[estimator] estimate` spell it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Group {
    /// The platform and everything rigidly fixed to it: mass, first moment, inertia (10).
    Payload,
    /// The central piston and the leg bodies (9).
    Legs,
    /// Per-limb Coulomb and viscous friction (8).
    Friction,
    /// Per-limb force offsets: a load-cell bias, an unmodelled constant load (4).
    Offsets,
}

impl Group {
    pub const ALL: [Group; 4] = [Group::Payload, Group::Legs, Group::Friction, Group::Offsets];

    pub fn name(self) -> &'static str {
        match self {
            Group::Payload => "payload",
            Group::Legs => "legs",
            Group::Friction => "friction",
            Group::Offsets => "offsets",
        }
    }

    /// The regressor columns of the group ([`super::regressor::PARAM_NAMES`] indices).
    pub fn columns(self) -> std::ops::Range<usize> {
        match self {
            Group::Payload => 0..10,
            Group::Legs => 10..N_INERTIAL,
            Group::Friction => COULOMB..VISCOUS + 4,
            Group::Offsets => OFFSET..N_PARAMS,
        }
    }

    /// The group a regressor column belongs to.
    pub fn of_column(j: usize) -> Group {
        *Group::ALL
            .iter()
            .find(|g| g.columns().contains(&j))
            .expect("every column is in a group")
    }
}

/// A set of groups; the default is what a user with the CAD of the legs wants estimated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct EstimateSet {
    bits: u8,
}

/// `--estimate` refused: the word and the words allowed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{word}` is not a parameter group; allowed: payload, legs, friction, offsets, all (comma-separated)")]
pub struct SetError {
    pub word: String,
}

impl EstimateSet {
    pub const DEFAULT: EstimateSet = EstimateSet {
        bits: (1 << Group::Payload as u8) | (1 << Group::Friction as u8),
    };
    pub const ALL: EstimateSet = EstimateSet { bits: 0b1111 };

    pub fn of(groups: &[Group]) -> Self {
        Self {
            bits: groups.iter().fold(0, |b, g| b | (1 << *g as u8)),
        }
    }

    pub fn contains(self, g: Group) -> bool {
        self.bits & (1 << g as u8) != 0
    }

    pub fn groups(self) -> impl Iterator<Item = Group> {
        Group::ALL.into_iter().filter(move |g| self.contains(*g))
    }

    /// Whether column `j` of the regressor is estimated.
    pub fn estimates(self, j: usize) -> bool {
        self.contains(Group::of_column(j))
    }

    /// The estimated columns, ascending.
    pub fn columns(self) -> Vec<usize> {
        (0..N_PARAMS).filter(|&j| self.estimates(j)).collect()
    }

    /// Parses "payload,friction", "all", or words from an array (`[estimator] estimate`).
    pub fn parse<'a>(words: impl IntoIterator<Item = &'a str>) -> Result<Self, SetError> {
        let mut bits = 0u8;
        let mut any = false;
        for w in words {
            let w = w.trim();
            any = true;
            bits |= match w {
                "all" => Self::ALL.bits,
                _ => {
                    let g = Group::ALL
                        .into_iter()
                        .find(|g| g.name() == w)
                        .ok_or_else(|| SetError {
                            word: w.escape_debug().to_string(),
                        })?;
                    1 << g as u8
                }
            };
        }
        if !any || bits == 0 {
            return Err(SetError {
                word: String::new(),
            });
        }
        Ok(Self { bits })
    }
}

impl Default for EstimateSet {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl std::str::FromStr for EstimateSet {
    type Err = SetError;
    fn from_str(s: &str) -> Result<Self, SetError> {
        Self::parse(s.split(','))
    }
}

impl fmt::Display for EstimateSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if *self == Self::ALL {
            return f.write_str("all");
        }
        let names: Vec<&str> = self.groups().map(Group::name).collect();
        f.write_str(&names.join(","))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sets_parse_print_and_select_their_columns() {
        let d: EstimateSet = "payload,friction".parse().unwrap();
        assert_eq!(d, EstimateSet::DEFAULT);
        assert_eq!(d.to_string(), "payload,friction");
        assert_eq!(d.columns().len(), 18);
        assert!(!d.estimates(OFFSET) && d.estimates(COULOMB) && d.estimates(0));
        assert_eq!(
            "all".parse::<EstimateSet>().unwrap().columns().len(),
            N_PARAMS
        );
        assert_eq!(EstimateSet::ALL.to_string(), "all");
        let e = "payload,lgs".parse::<EstimateSet>().unwrap_err();
        assert!(e.to_string().contains("`lgs`"), "{e}");
        assert!("".parse::<EstimateSet>().is_err());
        let mut covered = 0;
        for g in Group::ALL {
            covered += g.columns().len();
            for j in g.columns() {
                assert_eq!(Group::of_column(j), g);
            }
        }
        assert_eq!(covered, N_PARAMS);
    }
}
