//! The ROS 2 messages of the hand-off, `trajectory_msgs/msg/JointTrajectory`
//! and `nav_msgs/msg/Path`: their `ros2msg` definitions as rosbag2 stores
//! them, and their CDR encoding and decoding.
//!
//! A `ros2msg` schema is the top-level `.msg` text, then for each type it
//! uses (depth first, in field order, each once) a line of 80 `=`, a line
//! `MSG: package/Type` and that type's text — the layout of rosbag2's
//! `message_definition_cache.cpp`, which Foxglove and the `rosbags`
//! library parse. Field lists are those of `ros2/common_interfaces` and
//! `ros2/rcl_interfaces` (comments left out; they carry no meaning).

use super::cdr::{CdrError, CdrReader, CdrWriter};

/// `builtin_interfaces/Time` and `/Duration`: whole seconds and nanoseconds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Stamp {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, < 10⁹.
    pub nanosec: u32,
}

impl Stamp {
    /// From integer nanoseconds (≥ 0).
    pub fn from_nanos(ns: u64) -> Self {
        Self {
            sec: i32::try_from(ns / 1_000_000_000).expect("under 68 years"),
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }

    /// Seconds as a float.
    pub fn seconds(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }

    fn write(&self, w: &mut CdrWriter) {
        w.i32(self.sec);
        w.u32(self.nanosec);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            sec: r.i32()?,
            nanosec: r.u32()?,
        })
    }
}

/// `std_msgs/Header`.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    /// `stamp`.
    pub stamp: Stamp,
    /// `frame_id`.
    pub frame_id: String,
}

impl Header {
    fn write(&self, w: &mut CdrWriter) {
        self.stamp.write(w);
        w.string(&self.frame_id);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            stamp: Stamp::read(r)?,
            frame_id: r.string()?,
        })
    }
}

/// `trajectory_msgs/JointTrajectoryPoint`.
#[derive(Clone, Debug, PartialEq)]
pub struct JointTrajectoryPoint {
    /// rad.
    pub positions: Vec<f64>,
    /// rad/s.
    pub velocities: Vec<f64>,
    /// rad/s².
    pub accelerations: Vec<f64>,
    /// N m (left empty: the controller computes its own).
    pub effort: Vec<f64>,
    /// Since `header.stamp`.
    pub time_from_start: Stamp,
}

/// `trajectory_msgs/msg/JointTrajectory`.
#[derive(Clone, Debug, PartialEq)]
pub struct JointTrajectory {
    /// Stamp 0 means "start on receipt" to ros2_control's JTC.
    pub header: Header,
    /// In the order of each point's values.
    pub joint_names: Vec<String>,
    /// The waypoints.
    pub points: Vec<JointTrajectoryPoint>,
}

impl JointTrajectory {
    /// The schema name.
    pub const TYPE: &'static str = "trajectory_msgs/msg/JointTrajectory";

    /// The `ros2msg` schema text.
    pub fn definition() -> String {
        definition(
            "std_msgs/Header header\nstring[] joint_names\nJointTrajectoryPoint[] points\n",
            &[
                ("std_msgs/Header", HEADER),
                ("builtin_interfaces/Time", TIME),
                (
                    "trajectory_msgs/JointTrajectoryPoint",
                    "float64[] positions\nfloat64[] velocities\nfloat64[] accelerations\nfloat64[] effort\nbuiltin_interfaces/Duration time_from_start\n",
                ),
                ("builtin_interfaces/Duration", DURATION),
            ],
        )
    }

    /// The CDR message.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        self.header.write(&mut w);
        w.seq_len(self.joint_names.len());
        for n in &self.joint_names {
            w.string(n);
        }
        w.seq_len(self.points.len());
        for p in &self.points {
            w.f64_seq(&p.positions);
            w.f64_seq(&p.velocities);
            w.f64_seq(&p.accelerations);
            w.f64_seq(&p.effort);
            p.time_from_start.write(&mut w);
        }
        w.finish()
    }

    /// Decodes a CDR message; every byte must be used.
    pub fn decode(bytes: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(bytes)?;
        let header = Header::read(&mut r)?;
        let joint_names = (0..r.seq_len()?)
            .map(|_| r.string())
            .collect::<Result<_, _>>()?;
        let points = (0..r.seq_len()?)
            .map(|_| {
                Ok(JointTrajectoryPoint {
                    positions: r.f64_seq()?,
                    velocities: r.f64_seq()?,
                    accelerations: r.f64_seq()?,
                    effort: r.f64_seq()?,
                    time_from_start: Stamp::read(&mut r)?,
                })
            })
            .collect::<Result<_, CdrError>>()?;
        finished(&r)?;
        Ok(Self {
            header,
            joint_names,
            points,
        })
    }
}

/// `geometry_msgs/PoseStamped`: position (m) and orientation `(x, y, z, w)`.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseStamped {
    /// `header`.
    pub header: Header,
    /// `pose.position`.
    pub position: [f64; 3],
    /// `pose.orientation`, ROS order `(x, y, z, w)`.
    pub orientation_xyzw: [f64; 4],
}

/// `nav_msgs/msg/Path`.
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    /// `header`.
    pub header: Header,
    /// `poses`.
    pub poses: Vec<PoseStamped>,
}

impl Path {
    /// The schema name.
    pub const TYPE: &'static str = "nav_msgs/msg/Path";

    /// The `ros2msg` schema text.
    pub fn definition() -> String {
        definition(
            "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n",
            &[
                ("std_msgs/Header", HEADER),
                ("builtin_interfaces/Time", TIME),
                (
                    "geometry_msgs/PoseStamped",
                    "std_msgs/Header header\nPose pose\n",
                ),
                (
                    "geometry_msgs/Pose",
                    "Point position\nQuaternion orientation\n",
                ),
                ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n"),
                (
                    "geometry_msgs/Quaternion",
                    "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
                ),
            ],
        )
    }

    /// The CDR message.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        self.header.write(&mut w);
        w.seq_len(self.poses.len());
        for p in &self.poses {
            p.header.write(&mut w);
            for v in p.position.iter().chain(&p.orientation_xyzw) {
                w.f64(*v);
            }
        }
        w.finish()
    }

    /// Decodes a CDR message; every byte must be used.
    pub fn decode(bytes: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(bytes)?;
        let header = Header::read(&mut r)?;
        let poses = (0..r.seq_len()?)
            .map(|_| {
                let header = Header::read(&mut r)?;
                let mut v = [0.0; 7];
                for x in &mut v {
                    *x = r.f64()?;
                }
                Ok(PoseStamped {
                    header,
                    position: [v[0], v[1], v[2]],
                    orientation_xyzw: [v[3], v[4], v[5], v[6]],
                })
            })
            .collect::<Result<_, CdrError>>()?;
        finished(&r)?;
        Ok(Self { header, poses })
    }
}

const HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const TIME: &str = "int32 sec\nuint32 nanosec\n";
const DURATION: &str = "int32 sec\nuint32 nanosec\n";

/// The root text, then each dependency behind rosbag2's delimiter.
fn definition(root: &str, deps: &[(&str, &str)]) -> String {
    let mut s = root.to_owned();
    for (name, text) in deps {
        s.push_str(&"=".repeat(80));
        s.push_str("\nMSG: ");
        s.push_str(name);
        s.push('\n');
        s.push_str(text);
    }
    s
}

/// Trailing bytes are an error: a decoder that ignores them would accept
/// a message of another type.
fn finished(r: &CdrReader<'_>) -> Result<(), CdrError> {
    match r.remaining() {
        0 => Ok(()),
        n => Err(CdrError::Truncated {
            at: n,
            what: "message (bytes left over after the last field)",
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(frame: &str) -> Header {
        Header {
            stamp: Stamp::from_nanos(1_500_000_000),
            frame_id: frame.into(),
        }
    }

    #[test]
    fn a_joint_trajectory_encodes_to_the_documented_bytes_and_back() {
        let msg = JointTrajectory {
            header: header(""),
            joint_names: vec!["a".into()],
            points: vec![JointTrajectoryPoint {
                positions: vec![0.25],
                velocities: vec![],
                accelerations: vec![],
                effort: vec![],
                time_from_start: Stamp::from_nanos(10_000_000),
            }],
        };
        let b = msg.encode();
        // offsets below are counted after the 4-byte encapsulation header
        let mut expect = vec![0, 1, 0, 0];
        expect.extend(1i32.to_le_bytes()); // 0: stamp.sec
        expect.extend(500_000_000u32.to_le_bytes()); // 4: stamp.nanosec
        expect.extend(1u32.to_le_bytes()); // 8: frame_id "" has length 1 (its NUL)
        expect.extend([0, 0, 0, 0]); // 12: the NUL, 3 bytes of padding to 16
        expect.extend(1u32.to_le_bytes()); // 16: joint_names count
        expect.extend(2u32.to_le_bytes()); // 20: "a" has length 2
        expect.extend(b"a\0\0\0"); // 24: "a", NUL, 2 bytes of padding to 28
        expect.extend(1u32.to_le_bytes()); // 28: points count
        expect.extend(1u32.to_le_bytes()); // 32: positions count
        expect.extend([0, 0, 0, 0]); // 36: padding: a float64 starts at 40
        expect.extend(0.25f64.to_le_bytes()); // 40
        for _ in 0..3 {
            expect.extend(0u32.to_le_bytes()); // 48, 52, 56: empty sequences
        }
        expect.extend(0i32.to_le_bytes()); // 60: time_from_start.sec
        expect.extend(10_000_000u32.to_le_bytes()); // 64: nanosec
        assert_eq!(b, expect);
        assert_eq!(JointTrajectory::decode(&b).unwrap(), msg);
    }

    #[test]
    fn a_path_round_trips_and_its_poses_are_8_byte_aligned() {
        let pose = |k: u64| PoseStamped {
            header: Header {
                stamp: Stamp::from_nanos(k * 10_000_000),
                frame_id: "lbr_link_0".into(),
            },
            position: [0.1 * k as f64, 0.2, 0.3],
            orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
        };
        let msg = Path {
            header: header("lbr_link_0"),
            poses: (0..3).map(pose).collect(),
        };
        let b = msg.encode();
        assert_eq!(Path::decode(&b).unwrap(), msg);
        assert!(Path::decode(&b[..b.len() - 1]).is_err());
        let mut longer = b.clone();
        longer.extend([0; 8]);
        assert!(Path::decode(&longer).is_err());
    }

    #[test]
    fn the_definitions_follow_rosbag2s_layout() {
        let d = JointTrajectory::definition();
        let parts: Vec<&str> = d.split(&format!("{}\n", "=".repeat(80))).collect();
        assert_eq!(parts.len(), 5);
        assert!(parts[0].starts_with("std_msgs/Header header\n"));
        assert_eq!(
            parts[1..]
                .iter()
                .map(|p| p.lines().next().unwrap())
                .collect::<Vec<_>>(),
            [
                "MSG: std_msgs/Header",
                "MSG: builtin_interfaces/Time",
                "MSG: trajectory_msgs/JointTrajectoryPoint",
                "MSG: builtin_interfaces/Duration"
            ]
        );
        assert!(Path::definition().contains("MSG: geometry_msgs/Quaternion\nfloat64 x 0\n"));
    }
}
