//! What the arm wrote, as an MCAP file (Foxglove, the ROS 2 tools): the
//! joint trajectory on `/joint_states` as `sensor_msgs/JointState`-shaped
//! JSON messages (`header.stamp`, `name`, `position`, empty `velocity` and
//! `effort`), and the pen's trace on the page on `/pen` (`x`, `y` in metres
//! on the page, `pen_down`), one message each per sample, stamped with the
//! sample's time.

use std::collections::BTreeMap;
use std::io::{Seek, Write};

use crate::bridge::JointSample;
use crate::error::AppError;

/// The JSON schema of the joint messages (what Foxglove reads their fields
/// by).
const JOINT_STATE_SCHEMA: &str = r#"{"type":"object","properties":{"header":{"type":"object","properties":{"stamp":{"type":"object","properties":{"sec":{"type":"integer"},"nanosec":{"type":"integer"}}},"frame_id":{"type":"string"}}},"name":{"type":"array","items":{"type":"string"}},"position":{"type":"array","items":{"type":"number"}},"velocity":{"type":"array","items":{"type":"number"}},"effort":{"type":"array","items":{"type":"number"}}}}"#;
const PEN_SCHEMA: &str = r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"pen_down":{"type":"boolean"}}}"#;

/// The joint message of one sample.
pub fn joint_state(sample: &JointSample) -> serde_json::Value {
    let nanos = (sample.time * 1e9).round() as u64;
    serde_json::json!({
        "header": {
            "stamp": {"sec": nanos / 1_000_000_000, "nanosec": nanos % 1_000_000_000},
            "frame_id": "",
        },
        "name": lfd_core::arm::JOINT_NAMES,
        "position": sample.position,
        "velocity": [],
        "effort": [],
    })
}

/// The pen message of one sample.
pub fn pen(sample: &JointSample) -> serde_json::Value {
    serde_json::json!({"x": sample.page[0], "y": sample.page[1], "pen_down": sample.pen_down})
}

/// Writes `samples` to `out` as an MCAP file.
pub fn write<W: Write + Seek>(samples: &[JointSample], out: W) -> Result<(), AppError> {
    let fail = |e: mcap::McapError| AppError::io("cannot write", "the MCAP file", e);
    let mut writer = mcap::WriteOptions::new()
        .compression(None)
        .profile("")
        .create(out)
        .map_err(fail)?;
    let joints_schema = writer
        .add_schema(
            "sensor_msgs/JointState",
            "jsonschema",
            JOINT_STATE_SCHEMA.as_bytes(),
        )
        .map_err(fail)?;
    let pen_schema = writer
        .add_schema("lfd_studio/Pen", "jsonschema", PEN_SCHEMA.as_bytes())
        .map_err(fail)?;
    let none = BTreeMap::new();
    let joints = writer
        .add_channel(joints_schema, "/joint_states", "json", &none)
        .map_err(fail)?;
    let pen_channel = writer
        .add_channel(pen_schema, "/pen", "json", &none)
        .map_err(fail)?;
    for (i, sample) in samples.iter().enumerate() {
        let time = (sample.time * 1e9).round() as u64;
        for (channel, message) in [(joints, joint_state(sample)), (pen_channel, pen(sample))] {
            let header = mcap::records::MessageHeader {
                channel_id: channel,
                sequence: i as u32,
                log_time: time,
                publish_time: time,
            };
            writer
                .write_to_known_channel(&header, message.to_string().as_bytes())
                .map_err(fail)?;
        }
    }
    writer.finish().map_err(fail)?;
    Ok(())
}
