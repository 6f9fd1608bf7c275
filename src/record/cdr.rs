//! The two ROS 2 messages the recorder writes, in CDR (little-endian XCDR1, the `cdr` MCAP
//! message encoding) with their `ros2msg` schema text: `std_msgs/msg/String` (the URDF on
//! `/robot_description`, which Rerun turns into geometry) and `sensor_msgs/msg/JointState`
//! (limb lengths, rates and forces, which Rerun turns into named scalar series).
//!
//! Alignment is relative to the first byte after the 4-byte encapsulation header, as in CDR.

/// `std_msgs/msg/String` definition.
pub const STRING_SCHEMA: &str = "string data\n";

/// `sensor_msgs/msg/JointState` definition with its dependencies, in the concatenated form that
/// ROS 2 bags (and every MCAP reader) use.
pub const JOINT_STATE_SCHEMA: &str = "\
std_msgs/Header header
string[] name
float64[] position
float64[] velocity
float64[] effort
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
";

/// A little-endian CDR writer over a reused buffer.
pub struct CdrWriter<'a> {
    buf: &'a mut Vec<u8>,
}

impl<'a> CdrWriter<'a> {
    /// Clears `buf` and writes the encapsulation header (CDR_LE).
    pub fn new(buf: &'a mut Vec<u8>) -> Self {
        buf.clear();
        buf.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
        Self { buf }
    }

    fn align(&mut self, n: usize) {
        let pos = self.buf.len() - 4;
        let pad = (n - pos % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A string: length including the terminating NUL, the bytes, the NUL.
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }

    pub fn f64_seq(&mut self, v: &[f64]) {
        self.u32(v.len() as u32);
        for x in v {
            self.f64(*x);
        }
    }

    pub fn string_seq(&mut self, v: &[&str]) {
        self.u32(v.len() as u32);
        for s in v {
            self.string(s);
        }
    }

    /// `builtin_interfaces/Time` from nanoseconds since the epoch.
    pub fn time(&mut self, stamp_ns: u64) {
        self.i32((stamp_ns / 1_000_000_000) as i32);
        self.u32((stamp_ns % 1_000_000_000) as u32);
    }
}

/// Encodes a `std_msgs/msg/String` into `buf`.
pub fn encode_string(data: &str, buf: &mut Vec<u8>) {
    CdrWriter::new(buf).string(data);
}

/// Encodes a `sensor_msgs/msg/JointState` into `buf`.
pub fn encode_joint_state(
    stamp_ns: u64,
    frame_id: &str,
    names: &[&str],
    position: &[f64],
    velocity: &[f64],
    effort: &[f64],
    buf: &mut Vec<u8>,
) {
    let mut w = CdrWriter::new(buf);
    w.time(stamp_ns);
    w.string(frame_id);
    w.string_seq(names);
    w.f64_seq(position);
    w.f64_seq(velocity);
    w.f64_seq(effort);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn string_layout() {
        let mut buf = Vec::new();
        encode_string("ab", &mut buf);
        assert_eq!(buf, [0, 1, 0, 0, 3, 0, 0, 0, b'a', b'b', 0]);
    }

    #[test]
    fn joint_state_aligns_doubles_to_eight() {
        let mut buf = Vec::new();
        encode_joint_state(1_500_000_000, "", &["a"], &[1.0], &[], &[], &mut buf);
        // Offsets after the header: sec 0, nanosec 4, frame_id length 8 (NUL at 12), names
        // count 16, "a" length 20 (bytes 24..26), position count 28, the double at 32..40.
        let body = &buf[4..];
        assert_eq!(&body[0..4], &1i32.to_le_bytes());
        assert_eq!(&body[4..8], &500_000_000u32.to_le_bytes());
        assert_eq!(&body[8..12], &1u32.to_le_bytes());
        assert_eq!(&body[16..20], &1u32.to_le_bytes());
        assert_eq!(&body[20..24], &2u32.to_le_bytes());
        assert_eq!(&body[28..32], &1u32.to_le_bytes());
        assert_eq!(&body[32..40], &1.0f64.to_le_bytes());
        assert_eq!(body.len(), 48); // + velocity and effort counts (0)
    }
}
