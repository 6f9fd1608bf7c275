//! Why a plant cannot be built: its description (a URDF) cannot be read, is malformed, or does
//! not describe the 3UPS-PS robot. Each message names the file (or the generated URDF) and the
//! element at fault.

use thiserror::Error;

use crate::export::urdf_model::{UrdfError, UrdfFault};

#[derive(Debug, Error, Clone, PartialEq)]
pub enum PlantBuildError {
    /// The URDF file cannot be read (the system's message).
    #[error("{file}: cannot read: {reason}")]
    Read { file: String, reason: String },
    #[error(transparent)]
    Urdf(#[from] UrdfError),
    /// A well-formed URDF that the plant cannot use for the robot.
    #[error("{origin}: {fault}")]
    Unfit { origin: String, fault: UnfitUrdf },
    #[error(
        "[rapier] urdf names a file, which cannot take the scenario's [mismatch]; \
         leave rapier.urdf out to build from the (mismatched) parameters"
    )]
    UrdfWithMismatch,
}

/// A URDF that parses but does not describe the robot the plant simulates.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum UnfitUrdf {
    /// The joint coordinates of the initial state cannot be set.
    #[error(transparent)]
    Coordinates(#[from] UrdfFault),
    #[error("<loop_joint name=\"{loop_joint}\">: link `{link}` is massless; attach loop joints to links with an inertial")]
    MasslessLoopLink { loop_joint: String, link: String },
    #[error(
        "link `{link}`: the joint chain {chain:?} from `{from}` is not one the rapier plant \
         can build with impulse joints (a fixed, revolute or prismatic joint; three \
         revolutes through massless links about one point; or a U-joint cross pinned \
         to a fixed link); try rapier.articulation = \"multibody\""
    )]
    ImpulseChain {
        link: String,
        chain: Vec<String>,
        from: String,
    },
    #[error("joint `{joint}` cannot join a rapier multibody")]
    Multibody { joint: String },
    #[error("has no link `{link}` with a body")]
    NoBody { link: String },
    #[error("has no link `{link}`")]
    NoLink { link: String },
    #[error("`{link}` is the root")]
    RootLimb { link: String },
    #[error(
        "the joint `{joint}` driving limb {limb} must be prismatic between two links with bodies"
    )]
    NotPrismatic { joint: String, limb: &'static str },
    #[error("joint `{joint}` has no stroke limits")]
    NoStroke { joint: String },
    #[error("declares {count} loop joints; the 3UPS-PS robot has 3")]
    LoopCount { count: usize },
    #[error("its loops do not close at the initial state (error {error:.3e} m): it does not describe the robot parameters")]
    Unclosed { error: f64 },
}
