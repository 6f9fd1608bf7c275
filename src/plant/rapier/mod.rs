//! The rapier3d "true" plant (docs/rapier.md): rigid bodies and impulse joints built at run
//! time from the URDF ([`crate::export::urdf_model`] reads it, [`build`] turns it into rapier objects), so
//! that the controller is tested against dynamics it did not derive.
//!
//! - **Which URDF.** By default the plant generates the URDF in memory from the parameters it is
//!   given ([`crate::export::urdf::urdf`]), so a modified `robot.toml` and any scenario mismatch
//!   get a matching robot while the URDF reader is still what builds it; the committed
//!   `models/upsps.urdf` is that same text for the default parameters (a test checks it).
//!   `[rapier] urdf = "path"` reads a file instead (then the scenario may not ask for a mismatch).
//! - **Assembly.** The bodies are placed by the URDF's forward kinematics at the joint
//!   coordinates of the initial state ([`crate::export::urdf::joint_positions`], from the
//!   analytic inverse kinematics); the loop-closure error at t = 0 shows whether file and
//!   parameters agree.
//! - **Forces.** Each period (zero-order hold) and each rapier step: the actuator force along
//!   each prismatic joint, equal and opposite on piston and cylinder; the limb friction of
//!   docs/model.md, Friction (the analytic plant's smoothed law, applied implicitly by default, see
//!   [`RapierSettings::friction_theta`]); viscous torques -b omega_rel across every U and S
//!   joint; the disturbance wrench of Eq. (34) at A0; gravity from the parameters.
//! - **Events.** A plant event (`crate::plant::payload`) gives the platform body its own inertia
//!   plus the event's point mass from the start of its control step ([`RapierPlant::with_events`]).
//! - **Measurement.** x from the platform body (z of A0, ZYX Euler angles of its rotation, Eq. 1);
//!   x_dot from the velocity of A0 and phi_dot = E^-1 omega (docs/model.md, Variants).
//! - **Integrity.** Every period the loop-closure error (piston tip to platform point) and the
//!   strokes are measured; over the bound, past a stroke, or NaN, the step fails.

pub mod build;
pub mod plant;
pub mod settings;

pub use build::Articulation;
pub use plant::{RapierConfig, RapierPlant};
pub use settings::RapierSettings;
