//! The rosbag2 bag: a folder with `metadata.yaml` and one MCAP file
//! (`ros2` profile, `cdr` messages, `ros2msg` schemas), as `ros2 bag
//! record -s mcap` leaves it.
//!
//! - Two topics, one message each: the whole trajectory on the JTC's topic
//!   (`ros2 bag play` hands it to the controller as one goal), and the pen
//!   path for RViz.
//! - `metadata.yaml` is version 5, the newest Humble reads (Jazzy reads it
//!   too); the channel's `offered_qos_profiles` is the QoS rosbag2 records
//!   for a default publisher (reliable, volatile, keep last), so playback
//!   matches a default subscriber.
//! - Uncompressed, the library string fixed: the bytes are a function of the
//!   messages alone (no mcap crate version or clock inside).

use std::collections::BTreeMap;
use std::fmt::Write;
use std::io::Cursor;

use super::HandoffError;
use super::msgs::{JointTrajectory, Path};

/// The MCAP file's name inside the bag folder.
pub const BAG_FILE: &str = "trajectory_0.mcap";
/// The metadata file's name.
pub const METADATA_FILE: &str = "metadata.yaml";
/// The joint trajectory controller's topic in the LBR stack (namespace
/// `lbr`, controller `joint_trajectory_controller`).
pub const TRAJECTORY_TOPIC: &str = "/lbr/joint_trajectory_controller/joint_trajectory";
/// The pen path's topic.
pub const PATH_TOPIC: &str = "/robodraw/pen_path";

/// What rosbag2 records for a publisher with the default QoS
/// (metadata version ≤ 8 spelling: a YAML list in a string).
const DEFAULT_QOS: &str = "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n  avoid_ros_namespace_conventions: false";

/// A bag's two files.
#[derive(Clone, Debug, PartialEq)]
pub struct RosBag {
    /// `metadata.yaml`.
    pub metadata_yaml: String,
    /// The MCAP file.
    pub mcap: Vec<u8>,
}

struct Topic<'a> {
    name: &'a str,
    type_name: &'a str,
    definition: String,
    cdr: Vec<u8>,
}

/// The bag holding `trajectory` and `path` (one message each, at log time 0).
pub fn ros2_bag(trajectory: &JointTrajectory, path: &Path) -> Result<RosBag, HandoffError> {
    let topics = [
        Topic {
            name: TRAJECTORY_TOPIC,
            type_name: JointTrajectory::TYPE,
            definition: JointTrajectory::definition(),
            cdr: trajectory.encode(),
        },
        Topic {
            name: PATH_TOPIC,
            type_name: Path::TYPE,
            definition: Path::definition(),
            cdr: path.encode(),
        },
    ];
    Ok(RosBag {
        mcap: mcap_bytes(&topics).map_err(|e| HandoffError::Mcap(e.to_string()))?,
        metadata_yaml: metadata(&topics),
    })
}

fn mcap_bytes(topics: &[Topic<'_>]) -> Result<Vec<u8>, mcap::McapError> {
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .library("robodraw")
        .compression(None)
        .create(Cursor::new(Vec::new()))?;
    let qos = BTreeMap::from([("offered_qos_profiles".to_owned(), DEFAULT_QOS.to_owned())]);
    for (seq, t) in topics.iter().enumerate() {
        let schema = w.add_schema(t.type_name, "ros2msg", t.definition.as_bytes())?;
        let channel = w.add_channel(schema, t.name, "cdr", &qos)?;
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channel,
                sequence: seq as u32 + 1,
                log_time: 0,
                publish_time: 0,
            },
            &t.cdr,
        )?;
    }
    w.finish()?;
    Ok(w.into_inner().into_inner())
}

/// rosbag2's `metadata.yaml`, version 5.
fn metadata(topics: &[Topic<'_>]) -> String {
    let mut s = String::from(
        "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n  duration:\n    nanoseconds: 0\n  starting_time:\n    nanoseconds_since_epoch: 0\n",
    );
    let _ = writeln!(s, "  message_count: {}", topics.len());
    s.push_str("  topics_with_message_count:\n");
    for t in topics {
        let _ = write!(
            s,
            "    - topic_metadata:\n        name: {}\n        type: {}\n        serialization_format: cdr\n        offered_qos_profiles: \"{}\"\n      message_count: 1\n",
            t.name,
            t.type_name,
            DEFAULT_QOS.replace('\n', "\\n")
        );
    }
    let _ = write!(
        s,
        "  compression_format: \"\"\n  compression_mode: \"\"\n  relative_file_paths:\n    - {BAG_FILE}\n  files:\n    - path: {BAG_FILE}\n      starting_time:\n        nanoseconds_since_epoch: 0\n      duration:\n        nanoseconds: 0\n      message_count: {}\n",
        topics.len()
    );
    s
}

#[cfg(test)]
mod tests {
    use super::super::msgs::{Header, JointTrajectoryPoint, PoseStamped, Stamp};
    use super::*;

    fn messages() -> (JointTrajectory, Path) {
        let header = |f: &str| Header {
            stamp: Stamp::from_nanos(0),
            frame_id: f.into(),
        };
        let traj = JointTrajectory {
            header: header(""),
            joint_names: vec!["lbr_A1".into()],
            points: vec![JointTrajectoryPoint {
                positions: vec![0.5],
                velocities: vec![0.0],
                accelerations: vec![0.0],
                effort: vec![],
                time_from_start: Stamp::from_nanos(10_000_000),
            }],
        };
        let path = Path {
            header: header("lbr_link_0"),
            poses: vec![PoseStamped {
                header: header("lbr_link_0"),
                position: [0.8, 0.0, 0.2],
                orientation_xyzw: [1.0, 0.0, 0.0, 0.0],
            }],
        };
        (traj, path)
    }

    /// Read back with the mcap crate: the profile, the schemas, the
    /// channels with their QoS, and the CDR decoded to the messages.
    #[test]
    fn the_bag_reads_back_with_the_mcap_crate_and_decodes_to_the_messages() {
        let (traj, path) = messages();
        let bag = ros2_bag(&traj, &path).unwrap();
        let summary = mcap::Summary::read(&bag.mcap).unwrap().unwrap();
        assert_eq!(summary.stats.as_ref().unwrap().message_count, 2);
        let msgs: Vec<_> = mcap::MessageStream::new(&bag.mcap)
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(msgs.len(), 2);
        let (t, p) = (&msgs[0], &msgs[1]);
        assert_eq!(t.channel.topic, TRAJECTORY_TOPIC);
        assert_eq!(t.channel.message_encoding, "cdr");
        assert_eq!(t.channel.metadata["offered_qos_profiles"], DEFAULT_QOS);
        let schema = t.channel.schema.as_ref().unwrap();
        assert_eq!(schema.name, "trajectory_msgs/msg/JointTrajectory");
        assert_eq!(schema.encoding, "ros2msg");
        assert_eq!(&*schema.data, JointTrajectory::definition().as_bytes());
        assert_eq!(JointTrajectory::decode(&t.data).unwrap(), traj);
        assert_eq!(p.channel.topic, PATH_TOPIC);
        assert_eq!(p.channel.schema.as_ref().unwrap().name, "nav_msgs/msg/Path");
        assert_eq!(Path::decode(&p.data).unwrap(), path);
        assert_eq!(&bag.mcap[..8], b"\x89MCAP0\r\n");
    }

    #[test]
    fn the_bag_is_the_same_bytes_every_time() {
        let (traj, path) = messages();
        assert_eq!(ros2_bag(&traj, &path), ros2_bag(&traj, &path));
    }

    #[test]
    fn the_metadata_names_the_file_the_topics_and_their_types() {
        let (traj, path) = messages();
        let m = ros2_bag(&traj, &path).unwrap().metadata_yaml;
        assert!(m.starts_with("rosbag2_bagfile_information:\n  version: 5\n"));
        assert!(m.contains("  storage_identifier: mcap\n"));
        assert!(m.contains("        name: /lbr/joint_trajectory_controller/joint_trajectory\n        type: trajectory_msgs/msg/JointTrajectory\n        serialization_format: cdr\n"));
        assert!(m.contains("    - path: trajectory_0.mcap\n"));
        assert!(m.contains("  message_count: 2\n"));
    }
}
