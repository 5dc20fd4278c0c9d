//! MCAP trajectories: one `sensor_msgs/msg/JointState` message a sample on
//! a topic, schema encoding `ros2msg`, message encoding `cdr`, log time (and
//! header stamp) = sample time in ns. This opens in Foxglove, PlotJuggler,
//! rosbag2 and Python's `mcap-ros2-support`.

use crate::atomic::{self, Durability, IoError};
use crate::trajectory::{
    ReadOptions, ReadReport, Reading, TimeSource, TimeUsed, Trajectory, TrajectoryError,
};
use nalgebra::DMatrix;
use std::collections::{BTreeMap, BTreeSet};
use std::io::{Seek, Write};
use std::path::Path;

/// The `ros2msg` schema text of `std_msgs/Header` and its
/// `builtin_interfaces/Time`, as rosbag2 appends them to a message's own
/// definition (a macro, so that `concat!` can build the schema constants).
macro_rules! header_schema {
    () => {
        "================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id

================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"
    };
}
pub(crate) use header_schema;

/// Schema name of the messages.
pub const SCHEMA_NAME: &str = "sensor_msgs/msg/JointState";

/// The `ros2msg` schema text of `sensor_msgs/msg/JointState` with its
/// dependencies, in the layout rosbag2 writes.
pub const SCHEMA_TEXT: &str = concat!(
    "std_msgs/Header header

string[] name
float64[] position
float64[] velocity
float64[] effort

",
    header_schema!()
);

/// Schema name of point messages (the golf ball's centre).
pub const POINT_SCHEMA_NAME: &str = "geometry_msgs/msg/PointStamped";

/// The `ros2msg` schema text of `geometry_msgs/msg/PointStamped`.
pub const POINT_SCHEMA_TEXT: &str = concat!(
    "std_msgs/Header header
geometry_msgs/Point point

",
    header_schema!(),
    "
================================================================================
MSG: geometry_msgs/Point
float64 x
float64 y
float64 z
"
);

/// One decoded `JointState` message.
#[derive(Debug, Clone, PartialEq)]
pub struct JointState {
    /// Header stamp, seconds part.
    pub sec: i32,
    /// Header stamp, nanoseconds part.
    pub nanosec: u32,
    /// Header frame id.
    pub frame_id: String,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions, rad.
    pub position: Vec<f64>,
    /// Velocities, rad/s (may be empty).
    pub velocity: Vec<f64>,
    /// Efforts, N m (may be empty).
    pub effort: Vec<f64>,
}

/// CDR (XCDR1, little endian) as ROS 2 writes it: a 4-byte encapsulation
/// header, then each primitive aligned to its size relative to the end of
/// that header; strings carry their length including the NUL terminator.
pub(crate) mod cdr {
    pub struct Writer {
        pub buf: Vec<u8>,
    }

    impl Writer {
        pub fn new() -> Self {
            Self::reusing(Vec::new())
        }
        /// A writer into `buf`'s storage (its contents are dropped).
        pub fn reusing(mut buf: Vec<u8>) -> Self {
            buf.clear();
            buf.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
            Self { buf }
        }
        fn align(&mut self, n: usize) {
            while !(self.buf.len() - 4).is_multiple_of(n) {
                self.buf.push(0);
            }
        }
        pub fn u32(&mut self, v: u32) {
            self.align(4);
            self.buf.extend_from_slice(&v.to_le_bytes());
        }
        pub fn i32(&mut self, v: i32) {
            self.align(4);
            self.buf.extend_from_slice(&v.to_le_bytes());
        }
        pub fn string(&mut self, s: &str) {
            self.u32(s.len() as u32 + 1);
            self.buf.extend_from_slice(s.as_bytes());
            self.buf.push(0);
        }
        pub fn strings(&mut self, v: &[String]) {
            self.u32(v.len() as u32);
            v.iter().for_each(|s| self.string(s));
        }
        pub fn f64(&mut self, v: f64) {
            self.align(8);
            self.buf.extend_from_slice(&v.to_le_bytes());
        }
        /// A float64 sequence; like Fast CDR, no alignment for an empty one.
        pub fn f64s(&mut self, v: impl ExactSizeIterator<Item = f64>) {
            self.u32(v.len() as u32);
            if v.len() > 0 {
                self.align(8);
            }
            v.for_each(|x| self.buf.extend_from_slice(&x.to_le_bytes()));
        }
    }

    #[derive(Clone)]
    pub struct Reader<'a> {
        data: &'a [u8],
        pos: usize,
        little: bool,
    }

    impl<'a> Reader<'a> {
        pub fn new(data: &'a [u8]) -> Result<Self, String> {
            if data.len() < 4 {
                return Err(format!("{} bytes, too short for a CDR encapsulation header", data.len()));
            }
            let little = match data[1] {
                0x00 => false,
                0x01 => true,
                k => return Err(format!("unsupported CDR encapsulation kind {k:#04x}")),
            };
            Ok(Self { data: &data[4..], pos: 0, little })
        }
        fn align(&mut self, n: usize) {
            self.pos = self.pos.div_ceil(n) * n;
        }
        fn take<const N: usize>(&mut self, what: &str) -> Result<[u8; N], String> {
            self.align(N);
            let end = self.pos + N;
            let bytes = self
                .data
                .get(self.pos..end)
                .ok_or_else(|| format!("message ends inside {what} at byte {}", self.pos + 4))?;
            self.pos = end;
            let mut out = [0; N];
            out.copy_from_slice(bytes);
            if !self.little {
                out.reverse();
            }
            Ok(out)
        }
        pub fn u32(&mut self, what: &str) -> Result<u32, String> {
            Ok(u32::from_le_bytes(self.take(what)?))
        }
        pub fn i32(&mut self, what: &str) -> Result<i32, String> {
            Ok(i32::from_le_bytes(self.take(what)?))
        }
        pub fn f64(&mut self, what: &str) -> Result<f64, String> {
            Ok(f64::from_le_bytes(self.take(what)?))
        }
        /// The length of a sequence of `element`-byte items, checked
        /// against what is left of the message.
        pub fn length(&mut self, what: &str, element: usize) -> Result<usize, String> {
            let n = self.u32(what)? as usize;
            if n.saturating_mul(element) > self.data.len() - self.pos.min(self.data.len()) {
                return Err(format!("{what} claims {n} elements, more than the message holds"));
            }
            Ok(n)
        }
        pub fn string(&mut self, what: &str) -> Result<String, String> {
            let text = self.string_bytes(what)?;
            String::from_utf8(text.to_vec()).map_err(|_| format!("{what} is not UTF-8"))
        }
        /// A string's bytes without its NUL terminator, not checked for UTF-8.
        pub fn string_bytes(&mut self, what: &str) -> Result<&'a [u8], String> {
            let n = self.length(what, 1)?;
            let bytes = &self.data[self.pos..self.pos + n];
            self.pos += n;
            Ok(bytes.strip_suffix(&[0]).unwrap_or(bytes))
        }
        pub fn strings(&mut self, what: &str) -> Result<Vec<String>, String> {
            let n = self.length(what, 4)?;
            (0..n).map(|_| self.string(what)).collect()
        }
        pub fn f64s(&mut self, what: &str) -> Result<Vec<f64>, String> {
            let mut out = Vec::new();
            self.f64s_into(what, &mut out)?;
            Ok(out)
        }
        /// Appends a float64 sequence to `out`; returns its length.
        pub fn f64s_into(&mut self, what: &str, out: &mut Vec<f64>) -> Result<usize, String> {
            let n = self.length(what, 8)?;
            out.reserve(n);
            for _ in 0..n {
                out.push(self.f64(what)?);
            }
            Ok(n)
        }
    }
}

/// The CDR serialization of a `JointState` with these fields into `buf`'s
/// storage (its contents are dropped), without building the message.
fn encode_joint_state(
    buf: Vec<u8>,
    (sec, nanosec): (i32, u32),
    frame_id: &str,
    names: &[String],
    position: impl ExactSizeIterator<Item = f64>,
    velocity: impl ExactSizeIterator<Item = f64>,
    effort: impl ExactSizeIterator<Item = f64>,
) -> Vec<u8> {
    let mut w = cdr::Writer::reusing(buf);
    w.i32(sec);
    w.u32(nanosec);
    w.string(frame_id);
    w.strings(names);
    w.f64s(position);
    w.f64s(velocity);
    w.f64s(effort);
    w.buf
}

impl JointState {
    /// The CDR serialization of the message.
    pub fn encode(&self) -> Vec<u8> {
        let (position, velocity, effort) =
            (self.position.iter().copied(), self.velocity.iter().copied(), self.effort.iter().copied());
        let stamp = (self.sec, self.nanosec);
        encode_joint_state(Vec::new(), stamp, &self.frame_id, &self.name, position, velocity, effort)
    }

    /// Decodes a CDR-serialized message.
    pub fn decode(data: &[u8]) -> Result<Self, String> {
        let mut r = cdr::Reader::new(data)?;
        Ok(Self {
            sec: r.i32("header.stamp.sec")?,
            nanosec: r.u32("header.stamp.nanosec")?,
            frame_id: r.string("header.frame_id")?,
            name: r.strings("name")?,
            position: r.f64s("position")?,
            velocity: r.f64s("velocity")?,
            effort: r.f64s("effort")?,
        })
    }
}

/// Reads the `JointState` messages on `topic`, every joint, times as
/// [`TimeSource::Auto`] takes them ([`read_with`]).
pub fn read(path: &Path, topic: &str) -> Result<Trajectory, TrajectoryError> {
    Ok(read_with(path, &ReadOptions { topic, joints: &[], time: TimeSource::Auto })?.trajectory)
}

/// Reads the `JointState` messages on `options.topic` of the MCAP file
/// `path`, in log-time order. An MCAP file's order of messages is not their
/// time order (a recorder may write chunks out of order; readers order by
/// log time, as MCAP specifies), so messages are sorted by log time. A
/// sample's time is its `header.stamp` or its log time
/// ([`TimeSource`]), in seconds from the first sample; the times must
/// increase in log-time order. With `options.joints`, every message that
/// names them all gives a sample of them, in that order, and the others
/// are skipped and counted; without, every message must carry the same
/// joint names. Each message has one position per joint, and a velocity
/// and an effort per joint or none (`sensor_msgs/JointState` leaves them
/// empty when not measured); velocities and efforts are checked, not used.
pub fn read_with(path: &Path, options: &ReadOptions) -> Result<Reading, TrajectoryError> {
    let mut found = Found::default();
    collect(path, options.topic, &mut found)?;
    found.into_reading(path, options, 1)
}

/// Reads a rosbag2 directory `dir` as `ros2 bag record -s mcap` writes it:
/// `metadata.yaml` naming the MCAP files (`relative_file_paths`), whose
/// messages on `options.topic` are read together as [`read_with`] reads one
/// file's.
pub fn read_bag(dir: &Path, options: &ReadOptions) -> Result<Reading, TrajectoryError> {
    let files = bag_files(dir)?;
    let mut found = Found::default();
    for file in &files {
        collect(file, options.topic, &mut found)?;
    }
    found.into_reading(dir, options, files.len())
}

/// The MCAP files of the rosbag2 directory `dir`, from its
/// `metadata.yaml`. Only the keys phasemp needs are read from it: the
/// storage (which must be MCAP) and the file list, a YAML block sequence
/// under `relative_file_paths` as rosbag2 writes it.
fn bag_files(dir: &Path) -> Result<Vec<std::path::PathBuf>, TrajectoryError> {
    let metadata = dir.join("metadata.yaml");
    let bad = |message: String| TrajectoryError::Mcap { path: metadata.clone(), message };
    let text = crate::input::read_text(&metadata).map_err(|e| {
        IoError::new(&metadata, "cannot read the rosbag2 metadata (a bag directory holds metadata.yaml)", e)
    })?;
    let storage = yaml_values(&text, "storage_identifier").into_iter().next();
    if let Some(storage) = storage.filter(|s| s != "mcap") {
        return Err(bad(format!(
            "storage_identifier is {storage:?}; phasemp reads MCAP bags (record with `ros2 bag record -s mcap`, \
             or convert the bag with `ros2 bag convert`)"
        )));
    }
    let names = yaml_values(&text, "relative_file_paths");
    if names.is_empty() {
        return Err(bad("relative_file_paths lists no files; expected the bag's .mcap files".into()));
    }
    names
        .iter()
        .map(|name| {
            let file = Path::new(name);
            let plain = file.components().all(|c| matches!(c, std::path::Component::Normal(_)));
            if !plain || !name.ends_with(".mcap") {
                return Err(bad(format!(
                    "relative_file_paths names {name:?}; expected .mcap files inside the bag directory"
                )));
            }
            Ok(dir.join(file))
        })
        .collect()
}

/// The values of `key` in rosbag2's `metadata.yaml`: a scalar on its line
/// (`key: value`), or the items of a block sequence under it (`- value`
/// lines, as rosbag2 writes `relative_file_paths`); quotes removed.
fn yaml_values(text: &str, key: &str) -> Vec<String> {
    let unquote = |v: &str| v.trim().trim_matches(|c| c == '"' || c == '\'').to_string();
    let mut lines = text.lines();
    while let Some(line) = lines.next() {
        let trimmed = line.trim_start();
        let Some(rest) = trimmed.strip_prefix(key).and_then(|r| r.strip_prefix(':')) else { continue };
        if !rest.trim().is_empty() {
            return vec![unquote(rest)];
        }
        let indent = line.len() - trimmed.len();
        return lines
            .map_while(|l| {
                let item = l.trim_start();
                let deeper = l.len() - item.len() >= indent;
                item.strip_prefix("- ").filter(|_| deeper).map(unquote)
            })
            .collect();
    }
    Vec::new()
}

/// What the files of one reading hold: the topic's samples, and every
/// topic's message count (named when the topic is missing).
#[derive(Default)]
struct Found {
    samples: Samples,
    topics: BTreeMap<String, usize>,
}

/// Reads the messages on `topic` of the MCAP file `path` into `found`.
fn collect(path: &Path, topic: &str, found: &mut Found) -> Result<(), TrajectoryError> {
    let bytes = crate::input::read_regular(path, crate::input::RECORDING_LIMIT)
        .map_err(|e| IoError::new(path, "cannot read the trajectory file", e))?;
    let bad = |message: String| TrajectoryError::Mcap { path: path.to_path_buf(), message };
    if !bytes.starts_with(mcap::MAGIC) {
        return Err(bad("not an MCAP file (it does not start with the MCAP magic bytes)".into()));
    }
    if !bytes.ends_with(mcap::MAGIC) || bytes.len() < 2 * mcap::MAGIC.len() {
        return Err(bad(format!(
            "truncated MCAP file: it does not end with the MCAP magic bytes ({} bytes; was the recording cut short?)",
            bytes.len()
        )));
    }
    let Found { samples, topics } = found;
    let mut counts: BTreeMap<u16, usize> = BTreeMap::new();
    let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
    let mut channels: BTreeMap<u16, mcap::records::Channel> = BTreeMap::new();
    let mut messages = 0usize;
    // Channels on `topic` whose encoding and schema have been checked.
    let mut checked: BTreeSet<u16> = BTreeSet::new();
    for_each_record(&bytes, |record| {
        use mcap::records::Record;
        match record {
            Record::Schema { header, .. } => {
                schemas.insert(header.id, header.name);
                checked.clear();
            }
            Record::Channel(channel) => {
                checked.remove(&channel.id);
                channels.insert(channel.id, channel);
            }
            Record::Message { header, data } => {
                messages += 1;
                let Some(channel) = channels.get(&header.channel_id) else {
                    return Err(format!(
                        "message {messages} is on channel {}, which no channel record defines",
                        header.channel_id
                    ));
                };
                *counts.entry(header.channel_id).or_insert(0) += 1;
                if channel.topic != topic {
                    return Ok(());
                }
                if checked.insert(header.channel_id) {
                    check_channel(channel, schemas.get(&channel.schema_id))
                        .map_err(|m| format!("topic {topic}: {m}"))?;
                }
                samples.push(header.log_time, &data).map_err(|m| {
                    let k = samples.messages.len() + 1;
                    format!("message {k} on {topic} (log time {} ns): {m}", header.log_time)
                })?;
            }
            _ => {}
        }
        Ok(())
    })
    .map_err(bad)?;
    for (id, n) in &counts {
        *topics.entry(channels[id].topic.clone()).or_insert(0) += n;
    }
    Ok(())
}

impl Found {
    /// The reading of `path` (a file or a bag of `files` files).
    fn into_reading(
        self,
        path: &Path,
        options: &ReadOptions,
        files: usize,
    ) -> Result<Reading, TrajectoryError> {
        let topic = options.topic;
        if self.samples.messages.is_empty() {
            let available =
                self.topics.iter().map(|(t, n)| format!("{t} ({n} messages)")).collect::<Vec<_>>().join(", ");
            let available = if available.is_empty() { "none".into() } else { available };
            return Err(TrajectoryError::MissingTopic {
                path: path.to_path_buf(),
                topic: topic.into(),
                available,
            });
        }
        let messages = self.samples.messages.len();
        let bad = |message: String| TrajectoryError::Mcap { path: path.to_path_buf(), message };
        let (trajectory, skipped, time) = self.samples.into_trajectory(options).map_err(|e| match e {
            Refused::Joint { joint, available } => {
                TrajectoryError::MissingJoint { path: path.to_path_buf(), joint, available }
            }
            Refused::Message(m) => bad(format!("topic {topic}: {m}")),
        })?;
        let report = ReadReport { time, files, messages, skipped, ..ReadReport::default() };
        Ok(Reading { trajectory, report })
    }
}

/// Why a topic's messages give no trajectory.
#[derive(Debug, PartialEq)]
enum Refused {
    /// A chosen joint that no message names.
    Joint { joint: String, available: String },
    /// Anything else, with the message's place.
    Message(String),
}

impl From<String> for Refused {
    fn from(m: String) -> Self {
        Refused::Message(m)
    }
}

fn check_channel(channel: &mcap::records::Channel, schema: Option<&String>) -> Result<(), String> {
    if channel.message_encoding != "cdr" {
        return Err(format!("message encoding is {:?}, expected \"cdr\"", channel.message_encoding));
    }
    match schema {
        Some(name) if name == SCHEMA_NAME || name == "sensor_msgs/JointState" => Ok(()),
        Some(name) => Err(format!("schema is {name:?}, expected {SCHEMA_NAME:?}")),
        None => Err(format!("channel has no schema, expected {SCHEMA_NAME:?}")),
    }
}

/// Calls `f` on every record of the MCAP file `bytes`, chunks unpacked, in
/// file order. No record may be longer than the file itself, whether in a
/// chunk or not, and every chunk's CRC is checked before its records are
/// read: the mcap crate's own message stream leaves records inside chunks
/// unbounded, so a corrupt length there would abort the process on
/// allocation instead of giving an error.
fn for_each_record(
    bytes: &[u8],
    mut f: impl FnMut(mcap::records::Record<'_>) -> Result<(), String>,
) -> Result<(), String> {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let options = LinearReaderOptions::default()
        .with_record_length_limit(bytes.len().max(MAX_RECORD_BYTES))
        .with_validate_chunk_crcs(true)
        .with_prevalidate_chunk_crcs(true);
    let mut reader = LinearReader::new_with_options(options);
    let mut rest = bytes;
    let mut index = 0usize;
    let corrupt =
        |index: usize, e: mcap::McapError| format!("truncated or corrupt MCAP after {index} records: {e}");
    while let Some(event) = reader.next_event() {
        match event.map_err(|e| corrupt(index, e))? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            LinearReadEvent::Record { data, opcode } => {
                let record = mcap::parse_record(opcode, data).map_err(|e| corrupt(index, e))?;
                index += 1;
                f(record)?;
            }
        }
    }
    Ok(())
}

/// Longest record inside a chunk: a chunk decompresses to more than the
/// file's size, but no JointState message of a trajectory comes near this.
const MAX_RECORD_BYTES: usize = 64 << 20;

/// The samples of a topic's `JointState` messages, in file order, as they
/// are read: a message's joint names are compared in place with the first
/// message's and the last new list's (two publishers on one topic
/// alternate), so that reading one allocates nothing.
#[derive(Default)]
struct Samples {
    /// The distinct joint-name lists, in the order first met.
    name_lists: Vec<Vec<String>>,
    messages: Vec<SampleAt>,
    /// Every message's positions, one after the other.
    values: Vec<f64>,
}

/// Where one message's sample is in [`Samples`].
struct SampleAt {
    log_time: u64,
    /// `header.stamp`, ns.
    stamp: i64,
    /// Index into `name_lists`.
    names: usize,
    /// Its positions: `values[start..start + len]`.
    start: usize,
    len: usize,
    /// Lengths of its velocity and effort arrays.
    velocity: usize,
    effort: usize,
}

impl Samples {
    /// Reads the CDR message `data`, logged at `log_time` ns. Every field
    /// is checked as [`JointState::decode`] checks it.
    fn push(&mut self, log_time: u64, data: &[u8]) -> Result<(), String> {
        let mut r = cdr::Reader::new(data)?;
        let sec = r.i32("header.stamp.sec")?;
        let nanosec = r.u32("header.stamp.nanosec")?;
        std::str::from_utf8(r.string_bytes("header.frame_id")?)
            .map_err(|_| "header.frame_id is not UTF-8".to_string())?;
        let names = self.name_list(&mut r)?;
        let start = self.values.len();
        let len = r.f64s_into("position", &mut self.values)?;
        let mut lengths = [0; 2];
        for (what, n) in ["velocity", "effort"].into_iter().zip(&mut lengths) {
            *n = r.length(what, 8)?;
            (0..*n).try_for_each(|_| r.f64(what).map(drop))?;
        }
        let stamp = i64::from(sec) * 1_000_000_000 + i64::from(nanosec);
        let [velocity, effort] = lengths;
        self.messages.push(SampleAt { log_time, stamp, names, start, len, velocity, effort });
        Ok(())
    }

    /// The index in `name_lists` of the joint names `r` is at.
    fn name_list(&mut self, r: &mut cdr::Reader) -> Result<usize, String> {
        let n = r.length("name", 4)?;
        let last = self.name_lists.len().saturating_sub(1);
        for k in [0, last] {
            let Some(list) = self.name_lists.get(k) else { break };
            let mut probe = r.clone();
            let same = list.len() == n
                && list.iter().all(|name| probe.string_bytes("name").is_ok_and(|b| b == name.as_bytes()));
            if same {
                *r = probe;
                return Ok(k);
            }
        }
        let names: Vec<String> = (0..n).map(|_| r.string("name")).collect::<Result<_, _>>()?;
        if let Some(k) = self.name_lists.iter().position(|l| *l == names) {
            return Ok(k);
        }
        self.name_lists.push(names);
        Ok(self.name_lists.len() - 1)
    }

    /// The samples in log-time order (messages with equal log times in
    /// file order) of `options.joints` (or the first message's joints),
    /// the number of messages skipped for lacking one, and where the times
    /// came from.
    fn into_trajectory(self, options: &ReadOptions) -> Result<(Trajectory, usize, TimeUsed), Refused> {
        let Samples { name_lists, messages, values } = self;
        let mut order: Vec<&SampleAt> = messages.iter().collect();
        order.sort_by_key(|m| m.log_time);
        let chosen = options.joints.is_empty().then(|| name_lists[order[0].names].clone());
        let names = chosen.clone().unwrap_or_else(|| options.joints.to_vec());
        if names.is_empty() {
            return Err("message 1 names no joints".to_string().into());
        }
        // Per name list, the column of each chosen joint in it (None: skipped).
        let columns: Vec<Option<Vec<usize>>> = name_lists
            .iter()
            .map(|list| names.iter().map(|n| list.iter().position(|l| l == n)).collect())
            .collect();
        let used: Vec<(usize, &SampleAt)> = order
            .iter()
            .enumerate()
            .filter(|(_, m)| columns[m.names].is_some())
            .map(|(i, m)| (i, *m))
            .collect();
        if chosen.is_some()
            && let Some((i, m)) = order.iter().enumerate().find(|(_, m)| m.names != order[0].names)
        {
            return Err(format!(
                "message {} names joints [{}], message 1 [{}] (choose joints with demonstration.joints \
                 to take them from every message that names them)",
                i + 1,
                name_lists[m.names].join(", "),
                names.join(", ")
            )
            .into());
        }
        if used.is_empty() {
            return Err(no_message_names_them(&names, &name_lists));
        }
        let time = time_used(options.time, &used)?;
        let time_of = |m: &SampleAt| match time {
            TimeUsed::Log => m.log_time as i128,
            _ => m.stamp as i128,
        };
        check_increasing(&used, time, time_of)?;
        let start = time_of(used[0].1);
        let mut positions = Vec::with_capacity(used.len() * names.len());
        let mut times = Vec::with_capacity(used.len());
        for &(i, m) in &used {
            let own = &name_lists[m.names];
            let sample = &values[m.start..m.start + m.len];
            if m.len != own.len() {
                return Err(
                    format!("message {} has {} positions for {} joints", i + 1, m.len, own.len()).into()
                );
            }
            for (what, n) in [("velocity", m.velocity), ("effort", m.effort)] {
                if n != 0 && n != own.len() {
                    return Err(format!(
                        "message {} has {n} {what} values for {} joints (expected none or one per joint)",
                        i + 1,
                        own.len()
                    )
                    .into());
                }
            }
            let picked = columns[m.names].as_ref().expect("used messages name every chosen joint");
            if let Some(j) = picked.iter().position(|&c| !sample[c].is_finite()) {
                return Err(
                    format!("message {}: position of {} is {}", i + 1, names[j], sample[picked[j]]).into()
                );
            }
            let at = (time_of(m) - start) as f64 / 1e9;
            if times.last().is_some_and(|&before| at <= before) {
                // Distinct nanoseconds over 2^53 ns from the first sample.
                return Err(format!(
                    "message {} is {at} s after the first sample, not after the one before it in seconds \
                     (a stamp or log time too far from the first)",
                    i + 1
                )
                .into());
            }
            times.push(at);
            positions.extend(picked.iter().map(|&c| sample[c]));
        }
        let positions = DMatrix::from_row_slice(used.len(), names.len(), &positions);
        Ok((Trajectory { names, times, positions }, order.len() - used.len(), time))
    }
}

/// Why no message gives a sample of the chosen `names`: one that no
/// message names, or the lists the messages name.
fn no_message_names_them(names: &[String], name_lists: &[Vec<String>]) -> Refused {
    if let Some(joint) = names.iter().find(|n| !name_lists.iter().any(|l| l.contains(n))) {
        let mut all: Vec<&str> = Vec::new();
        for n in name_lists.iter().flatten() {
            if !all.contains(&n.as_str()) {
                all.push(n);
            }
        }
        return Refused::Joint { joint: joint.clone(), available: all.join(", ") };
    }
    let lists: Vec<String> = name_lists.iter().map(|l| format!("[{}]", l.join(", "))).collect();
    Refused::Message(format!(
        "no message names every chosen joint [{}]; the messages name {}",
        names.join(", "),
        lists.join(", ")
    ))
}

/// Where the times of the `used` messages come from as `source` asks.
fn time_used(source: TimeSource, used: &[(usize, &SampleAt)]) -> Result<TimeUsed, Refused> {
    let stamped = used.iter().any(|(_, m)| m.stamp != 0);
    Ok(match source {
        TimeSource::Log => TimeUsed::Log,
        TimeSource::Auto if !stamped => TimeUsed::Log,
        TimeSource::Header if !stamped => {
            return Err(Refused::Message(
                "every header.stamp is zero (the publisher does not set it): demonstration.time = \"header\" \
                 needs stamps; use demonstration.time = \"log\" (the time the recorder received each message)"
                    .into(),
            ));
        }
        TimeSource::Auto | TimeSource::Header => TimeUsed::Header,
    })
}

/// The times of the `used` messages (log-time order) must increase: a
/// header stamp that goes back or repeats, or two messages logged at one
/// time, is an error naming both messages and their times.
fn check_increasing(
    used: &[(usize, &SampleAt)],
    time: TimeUsed,
    time_of: impl Fn(&SampleAt) -> i128,
) -> Result<(), Refused> {
    let Some(k) = used.windows(2).position(|w| time_of(w[1].1) <= time_of(w[0].1)) else { return Ok(()) };
    let ((a, ma), (b, mb)) = (used[k], used[k + 1]);
    // Exactly as the stamp holds it (sec.nanosec), as `ros2 bag` tools print it.
    let seconds = |m: &SampleAt| {
        let ns = time_of(m);
        format!("{}.{:09} s", ns.div_euclid(1_000_000_000), ns.rem_euclid(1_000_000_000))
    };
    let message = match time {
        TimeUsed::Log => format!(
            "messages {} and {} (in log-time order) have the same log time, {} ns: a sample time must not repeat",
            a + 1,
            b + 1,
            ma.log_time
        ),
        _ => format!(
            "message {} (in log-time order; sample {} of the chosen joints) has header.stamp {}, message {} \
             before it {}: sample times must increase (the stamp goes back or repeats; \
             demonstration.time = \"log\" takes the receive times instead)",
            b + 1,
            k + 2,
            seconds(mb),
            a + 1,
            seconds(ma)
        ),
    };
    Err(Refused::Message(message))
}

/// Writes `trajectory` as MCAP on `topic`, atomically, with `durability`
/// ([`crate::formats::write`] picks the format by extension). Velocities
/// are the finite-difference estimates of [`Trajectory::velocities`];
/// efforts are empty. The output depends only on the trajectory
/// (single-threaded compression, no wall-clock time anywhere).
pub fn write_with(
    path: &Path,
    topic: &str,
    trajectory: &Trajectory,
    durability: Durability,
) -> Result<(), TrajectoryError> {
    write_topics_and_points(path, &[Topic { name: topic, trajectory, effort: None }], &[], durability)
}

/// One topic of an MCAP file with several (e.g. link angles on
/// `/joint_states` and motor angles on `/motor_states`).
#[derive(Debug, Clone, Copy)]
pub struct Topic<'a> {
    /// Topic name.
    pub name: &'a str,
    /// Its samples.
    pub trajectory: &'a Trajectory,
    /// `JointState.effort` per sample and joint (N m), or empty efforts.
    pub effort: Option<&'a DMatrix<f64>>,
}

/// Points in time on a topic of their own: `PointStamped` messages.
#[derive(Debug, Clone, Copy)]
pub struct PointTopic<'a> {
    /// Topic name.
    pub name: &'a str,
    /// The header's frame id.
    pub frame_id: &'a str,
    /// Time (s), x, y, z (m), one row a message.
    pub samples: &'a [[f64; 4]],
}

/// Sample times an MCAP file holds, in seconds: from 0 (log times are
/// unsigned nanoseconds) to below 2^31 (the header stamp's seconds are an
/// `int32`).
pub const TIMES: std::ops::Range<f64> = 0.0..2_147_483_648.0;

/// A sample time in [`TIMES`] as a log time, ns (0 for a time below).
fn nanoseconds(t: f64) -> u64 {
    // `as` saturates: a negative or NaN time gives 0, which `check_times`
    // keeps out of the files.
    (t * 1e9).round() as u64
}

/// Sample times a file can hold and read back: each in [`TIMES`], and no
/// two at the same nanosecond (a reader orders messages by log time, and
/// refuses two at one time).
fn check_times(times: impl ExactSizeIterator<Item = f64>) -> Result<(), String> {
    let mut stamps = Vec::with_capacity(times.len());
    for (i, t) in times.enumerate() {
        if !TIMES.contains(&t) {
            return Err(format!(
                "sample {} is at {t} s; an MCAP file holds times from 0 to below 2^31 s \
                 (unsigned nanosecond log times, int32 header seconds)",
                i + 1
            ));
        }
        stamps.push((nanoseconds(t), i));
    }
    if !stamps.is_sorted() {
        stamps.sort_unstable();
    }
    if let Some(w) = stamps.windows(2).find(|w| w[0].0 == w[1].0) {
        let (a, b) = (w[0].1.min(w[1].1), w[0].1.max(w[1].1));
        return Err(format!(
            "samples {} and {} are both at {} ns; sample times must differ by at least 1 ns",
            a + 1,
            b + 1,
            w[0].0
        ));
    }
    Ok(())
}

/// The CDR serialization of a `PointStamped` at `t` seconds.
pub fn encode_point(t: f64, frame_id: &str, p: [f64; 3]) -> Vec<u8> {
    let ns = nanoseconds(t);
    let mut w = cdr::Writer::new();
    w.i32((ns / 1_000_000_000) as i32);
    w.u32((ns % 1_000_000_000) as u32);
    w.string(frame_id);
    p.iter().for_each(|&x| w.f64(x));
    w.buf
}

/// Writes every topic into one MCAP file, atomically, messages interleaved
/// by sample (sample `i` of every topic, then sample `i + 1`). Deterministic
/// like [`write_with`].
pub fn write_topics(path: &Path, topics: &[Topic]) -> Result<(), TrajectoryError> {
    write_topics_and_points(path, topics, &[], Durability::Synced)
}

/// [`write_topics`] with point topics after the joint topics at each
/// sample, and with `durability`.
pub fn write_topics_and_points(
    path: &Path,
    topics: &[Topic],
    points: &[PointTopic],
    durability: Durability,
) -> Result<(), TrajectoryError> {
    let bad = |message: String| TrajectoryError::Samples { path: path.to_path_buf(), message };
    let names = topics.iter().map(|t| t.name).chain(points.iter().map(|p| p.name));
    for (k, name) in names.clone().enumerate() {
        if names.clone().take(k).any(|n| n == name) {
            return Err(bad(format!("topic {name} is given twice; a file holds each topic once")));
        }
    }
    for t in topics {
        crate::trajectory::check_names(&t.trajectory.names, path)?;
        if let Some(e) = t.effort
            && e.shape() != t.trajectory.positions.shape()
        {
            return Err(bad(format!("topic {}: efforts do not match the positions in shape", t.name)));
        }
        crate::trajectory::check_positions(t.trajectory)
            .map_err(|m| bad(format!("topic {}: {m}", t.name)))?;
        check_times(t.trajectory.times.iter().copied()).map_err(|m| bad(format!("topic {}: {m}", t.name)))?;
    }
    for p in points {
        check_times(p.samples.iter().map(|s| s[0])).map_err(|m| bad(format!("topic {}: {m}", p.name)))?;
    }
    atomic::write_file_with(path, durability, |w| write_to(w, topics, points))?;
    Ok(())
}

/// The writer's header: the profile of ROS 2 files, and this library as
/// the writer, so that the bytes depend on nothing but the messages.
const PROFILE: &str = "ros2";
const LIBRARY: &str = concat!("phasemp ", env!("CARGO_PKG_VERSION"));

/// zstd level of the chunks: the fastest positive level (the files are
/// mostly float samples, which compress to ~41 % at any level).
const ZSTD_LEVEL: u32 = 1;

/// How the mcap crate writes phasemp's files: chunks of about 1 MiB of
/// records, zstd, indexed, with statistics and summary offsets; zstd in its
/// single-threaded mode on the calling thread, not with the crate's default
/// of a worker per physical core, so that the chunks do not depend on the
/// machine's core count.
fn write_options() -> mcap::WriteOptions {
    mcap::WriteOptions::new()
        .profile(PROFILE)
        .library(LIBRARY)
        .compression(Some(mcap::Compression::Zstd))
        .compression_level(ZSTD_LEVEL)
        .compression_threads(0)
        .chunk_size(Some(mcap::WriteOptions::DEFAULT_CHUNK_SIZE))
}

fn write_to<W: Write + Seek>(w: W, topics: &[Topic], points: &[PointTopic]) -> std::io::Result<()> {
    write_records(w, topics, points).map_err(io_error)
}

fn io_error(e: mcap::McapError) -> std::io::Error {
    match e {
        mcap::McapError::Io(e) => e,
        e => std::io::Error::other(e),
    }
}

/// Writes one CDR `message` on `topic` at log time 0 into `w`, its schema
/// `(name, ros2msg text)`, as phasemp writes every MCAP file.
pub(crate) fn write_one_message<W: Write + Seek>(
    w: W,
    topic: &str,
    (name, text): (&str, &str),
    message: &[u8],
) -> std::io::Result<()> {
    let write = || -> mcap::McapResult<()> {
        let mut writer = mcap::Writer::with_options(w, write_options())?;
        let schema = writer.add_schema(name, "ros2msg", text.as_bytes())?;
        let channel = writer.add_channel(schema, topic, "cdr", &BTreeMap::new())?;
        let header =
            mcap::records::MessageHeader { channel_id: channel, sequence: 0, log_time: 0, publish_time: 0 };
        writer.write_to_known_channel(&header, message)?;
        writer.finish()?;
        Ok(())
    };
    write().map_err(io_error)
}

fn write_records<W: Write + Seek>(w: W, topics: &[Topic], points: &[PointTopic]) -> mcap::McapResult<()> {
    let mut writer = mcap::Writer::with_options(w, write_options())?;
    let no_metadata = BTreeMap::new();
    let schema = writer.add_schema(SCHEMA_NAME, "ros2msg", SCHEMA_TEXT.as_bytes())?;
    let mut channels = Vec::with_capacity(topics.len());
    for t in topics {
        channels.push(writer.add_channel(schema, t.name, "cdr", &no_metadata)?);
    }
    let mut point_channels = Vec::with_capacity(points.len());
    if !points.is_empty() {
        let schema = writer.add_schema(POINT_SCHEMA_NAME, "ros2msg", POINT_SCHEMA_TEXT.as_bytes())?;
        for p in points {
            point_channels.push(writer.add_channel(schema, p.name, "cdr", &no_metadata)?);
        }
    }
    let velocities: Vec<DMatrix<f64>> = topics.iter().map(|t| t.trajectory.velocities()).collect();
    let longest =
        topics.iter().map(|t| t.trajectory.len()).chain(points.iter().map(|p| p.samples.len())).max();
    // One message buffer for the whole file: the encoding allocates nothing
    // per message.
    let mut message = Vec::new();
    let longest = longest.unwrap_or(0);
    let no_effort = DMatrix::<f64>::zeros(longest, 0);
    let header = |channel_id, i: usize, ns| mcap::records::MessageHeader {
        channel_id,
        sequence: i as u32,
        log_time: ns,
        publish_time: ns,
    };
    for i in 0..longest {
        for ((topic, &channel), velocity) in topics.iter().zip(&channels).zip(&velocities) {
            let trajectory = topic.trajectory;
            let Some(&t) = trajectory.times.get(i) else { continue };
            let ns = nanoseconds(t);
            let stamp = ((ns / 1_000_000_000) as i32, (ns % 1_000_000_000) as u32);
            let effort = topic.effort.unwrap_or(&no_effort).row(i);
            let (position, velocity) = (trajectory.positions.row(i), velocity.row(i));
            let (position, velocity, effort) =
                (position.iter().copied(), velocity.iter().copied(), effort.iter().copied());
            message = encode_joint_state(message, stamp, "", &trajectory.names, position, velocity, effort);
            writer.write_to_known_channel(&header(channel, i, ns), &message)?;
        }
        for (p, &channel) in points.iter().zip(&point_channels) {
            let Some(&[t, x, y, z]) = p.samples.get(i) else { continue };
            let data = encode_point(t, p.frame_id, [x, y, z]);
            writer.write_to_known_channel(&header(channel, i, nanoseconds(t)), &data)?;
        }
    }
    writer.finish()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state() -> JointState {
        JointState {
            sec: 3,
            nanosec: 500,
            frame_id: "base".into(),
            name: vec!["j1".into(), "joint_2".into()],
            position: vec![0.25, -1.5],
            velocity: vec![],
            effort: vec![1.0, 2.0],
        }
    }

    #[test]
    fn cdr_round_trip_and_layout() {
        let s = state();
        let bytes = s.encode();
        assert_eq!(&bytes[..4], &[0, 1, 0, 0]);
        // stamp (8) + frame_id (4 + 5) -> 17, pad to 20, name count at 20.
        assert_eq!(u32::from_le_bytes(bytes[4 + 20..4 + 24].try_into().unwrap()), 2);
        assert_eq!(JointState::decode(&bytes).unwrap(), s);
    }

    #[test]
    fn truncated_message_is_an_error() {
        let bytes = state().encode();
        let e = JointState::decode(&bytes[..bytes.len() - 3]).unwrap_err();
        assert!(e.contains("effort"), "{e}");
    }

    fn state_named(names: &[&str], position: f64) -> JointState {
        let name = names.iter().map(|n| n.to_string()).collect();
        JointState { name, position: vec![position; names.len()], ..state() }
    }

    #[test]
    fn names_are_checked_against_the_first_message_in_log_time_order() {
        // In file order the odd one out comes first; in log-time order it is
        // the third, and the first is what it is compared with.
        let mut samples = Samples::default();
        samples.push(200, &state_named(&["b"], 2.0).encode()).unwrap();
        samples.push(0, &state_named(&["a"], 0.0).encode()).unwrap();
        samples.push(100, &state_named(&["a"], 1.0).encode()).unwrap();
        let log = ReadOptions { topic: "/joint_states", joints: &[], time: TimeSource::Log };
        let Err(Refused::Message(e)) = samples.into_trajectory(&log) else { panic!("accepted") };
        assert!(e.starts_with("message 3 names joints [b], message 1 [a] (choose joints"), "{e}");
        let mut samples = Samples::default();
        for (k, t) in [2u64, 0, 1].into_iter().enumerate() {
            samples.push(t, &state_named(&["a", "b"], k as f64).encode()).unwrap();
        }
        let (t, skipped, time) = samples.into_trajectory(&log).unwrap();
        assert_eq!((skipped, time), (0, TimeUsed::Log));
        assert_eq!(t.names, ["a", "b"]);
        assert_eq!(t.positions.column(0).as_slice(), &[1.0, 2.0, 0.0]);
    }

    #[test]
    fn chosen_joints_are_taken_by_name_and_the_messages_without_them_counted() {
        let mut samples = Samples::default();
        let msg = |names: &[&str], stamp: i32| {
            let mut m = state_named(names, 0.0);
            m.position = (0..names.len()).map(|k| stamp as f64 * 10.0 + k as f64).collect();
            (m.sec, m.nanosec, m.velocity, m.effort) = (stamp, 0, vec![], vec![0.0; names.len()]);
            m.encode()
        };
        samples.push(0, &msg(&["c", "grip", "a", "b"], 1)).unwrap();
        samples.push(5, &msg(&["grip"], 0)).unwrap();
        samples.push(10, &msg(&["b", "a", "c"], 2)).unwrap();
        samples.push(15, &msg(&["grip"], 0)).unwrap();
        samples.push(20, &msg(&["a", "grip", "c", "b"], 3)).unwrap();
        let joints = ["a".to_string(), "b".to_string()];
        let options = ReadOptions { topic: "/joint_states", joints: &joints, time: TimeSource::Auto };
        let (t, skipped, time) = samples.into_trajectory(&options).unwrap();
        assert_eq!((skipped, time), (2, TimeUsed::Header));
        assert_eq!(t.names, ["a", "b"]);
        assert_eq!(t.times, [0.0, 1.0, 2.0], "the stamps (1, 2, 3 s), not the log times");
        assert_eq!(t.positions.row(0).iter().copied().collect::<Vec<_>>(), [12.0, 13.0]);
        assert_eq!(t.positions.row(1).iter().copied().collect::<Vec<_>>(), [21.0, 20.0]);
        assert_eq!(t.positions.row(2).iter().copied().collect::<Vec<_>>(), [30.0, 33.0]);
    }

    #[test]
    fn a_velocity_or_effort_array_holds_one_value_per_joint_or_none() {
        let mut samples = Samples::default();
        let mut m = state_named(&["a", "b"], 1.0);
        m.velocity = vec![0.5];
        samples.push(0, &m.encode()).unwrap();
        let options = ReadOptions { topic: "/joint_states", joints: &[], time: TimeSource::Log };
        let Err(Refused::Message(e)) = samples.into_trajectory(&options) else { panic!("accepted") };
        assert_eq!(e, "message 1 has 1 velocity values for 2 joints (expected none or one per joint)");
    }

    #[test]
    fn rosbag2_metadata_names_its_storage_and_files() {
        let text = "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  files:\n  \
                    - path: a_0.mcap\n    message_count: 3\n  relative_file_paths:\n  - a_0.mcap\n  - \"a_1.mcap\"\n  \
                    ros_distro: humble\n";
        assert_eq!(yaml_values(text, "storage_identifier"), ["mcap"]);
        assert_eq!(yaml_values(text, "relative_file_paths"), ["a_0.mcap", "a_1.mcap"]);
        assert!(yaml_values(text, "absent").is_empty());
    }

    /// Reading a message's sample in place accepts exactly the messages
    /// `JointState::decode` accepts, with the same error or positions: for
    /// every truncation and every byte set to each of a few values.
    #[test]
    fn a_sample_read_in_place_is_the_decoded_message() {
        let valid = state().encode();
        let mut cases: Vec<Vec<u8>> = (0..=valid.len()).map(|n| valid[..n].to_vec()).collect();
        for at in 0..valid.len() {
            for byte in [0x00, 0x01, 0x7f, 0x80, 0xff, valid[at].wrapping_add(1)] {
                let mut edited = valid.clone();
                edited[at] = byte;
                cases.push(edited);
            }
        }
        for bytes in cases {
            let mut samples = Samples::default();
            match (JointState::decode(&bytes), samples.push(7, &bytes)) {
                (Ok(s), Ok(())) => {
                    assert_eq!(samples.name_lists[0], s.name);
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&samples.values), bits(&s.position));
                }
                (Err(a), Err(b)) => assert_eq!(a, b),
                (a, b) => panic!("{bytes:?}: decode {a:?}, in place {b:?}"),
            }
        }
    }

    #[test]
    fn messages_are_ordered_by_log_time_and_a_repeated_time_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.mcap");
        let q = DMatrix::from_row_slice(3, 1, &[1.0, 2.0, 3.0]);
        let names = vec!["a".to_string()];
        let out_of_order =
            Trajectory { names: names.clone(), times: vec![0.0, 0.2, 0.1], positions: q.clone() };
        write_with(&path, "/joint_states", &out_of_order, Durability::Synced).unwrap();
        let back = read(&path, "/joint_states").unwrap();
        assert_eq!(back.times.len(), 3);
        assert!((back.times[1] - 0.1).abs() < 1e-9 && (back.times[2] - 0.2).abs() < 1e-9);
        assert_eq!(back.positions.as_slice(), &[1.0, 3.0, 2.0], "each position keeps its time");
        // Such a file is not written (see below), but another writer's may
        // be read: written here past the checks.
        let repeated = Trajectory { names, times: vec![0.0, 0.1, 0.1], positions: q };
        let topic = Topic { name: "/joint_states", trajectory: &repeated, effort: None };
        write_to(std::fs::File::create(&path).unwrap(), &[topic], &[]).unwrap();
        let e = read(&path, "/joint_states").unwrap_err().to_string();
        assert!(
            e.contains("message 3 (in log-time order; sample 3 of the chosen joints) has header.stamp 0.100000000 s, \
                        message 2 before it 0.100000000 s: sample times must increase"),
            "{e}"
        );
        let log = ReadOptions { topic: "/joint_states", joints: &[], time: TimeSource::Log };
        let e = read_with(&path, &log).unwrap_err().to_string();
        assert!(
            e.contains("messages 2 and 3 (in log-time order) have the same log time, 100000000 ns"),
            "{e}"
        );
    }

    #[test]
    fn file_round_trip_is_exact_and_deterministic() {
        let q = DMatrix::from_fn(50, 3, |i, j| (i as f64 * 0.01 + j as f64).cos());
        let t = Trajectory::at_rate(vec!["a".into(), "b".into(), "c".into()], q, 480.0);
        let dir = tempfile::tempdir().unwrap();
        let (p1, p2) = (dir.path().join("1.mcap"), dir.path().join("2.mcap"));
        write_with(&p1, "/joint_states", &t, Durability::Synced).unwrap();
        write_with(&p2, "/joint_states", &t, Durability::Synced).unwrap();
        assert_eq!(std::fs::read(&p1).unwrap(), std::fs::read(&p2).unwrap());
        let back = read(&p1, "/joint_states").unwrap();
        assert_eq!(back.names, t.names);
        assert_eq!(back.positions, t.positions);
        for (a, b) in back.times.iter().zip(&t.times) {
            assert!((a - b).abs() < 1e-9);
        }
    }

    /// A trajectory of `times` (one joint).
    fn at(times: &[f64]) -> Trajectory {
        let positions = DMatrix::from_fn(times.len(), 1, |i, _| i as f64);
        Trajectory { names: vec!["a".into()], times: times.to_vec(), positions }
    }

    /// What a file cannot hold is refused naming the sample and its time,
    /// and nothing is written: the reader would refuse it, or the time
    /// would change on the way.
    #[test]
    fn times_a_file_cannot_hold_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.mcap");
        for (times, says) in [
            (&[0.0, -0.1][..], "sample 2 is at -0.1 s; an MCAP file holds times from 0 to below 2^31 s"),
            (&[f64::NAN, 1.0], "sample 1 is at NaN s"),
            (&[0.0, f64::INFINITY], "sample 2 is at inf s"),
            (&[0.0, 2_147_483_648.0], "sample 2 is at 2147483648 s"),
            (&[0.0, 2e10], "sample 2 is at 20000000000 s"),
            (&[0.2, 0.1, 0.2 + 4e-10], "samples 1 and 3 are both at 200000000 ns"),
        ] {
            let e = write_with(&path, "/j", &at(times), Durability::Synced).unwrap_err().to_string();
            assert!(e.contains(&format!("t.mcap: topic /j: {says}")), "{times:?}: {e}");
            assert!(!path.exists(), "{times:?}");
        }
        let ball =
            PointTopic { name: "/ball", frame_id: "world", samples: &[[0.0, 1.0, 2.0, 3.0], [-1.0; 4]] };
        let joints = Topic { name: "/j", trajectory: &at(&[0.0, 1.0]), effort: None };
        let e = write_topics_and_points(&path, &[joints], &[ball], Durability::Synced).unwrap_err();
        assert!(e.to_string().contains("topic /ball: sample 2 is at -1 s"), "{e}");
        // The last time a file holds reads back to the nanosecond.
        let last = 2_147_483_647.999_999;
        write_with(&path, "/j", &at(&[0.0, last]), Durability::Synced).unwrap();
        let back = read(&path, "/j").unwrap();
        assert_eq!((back.times[1] * 1e9).round(), (last * 1e9).round());
    }

    #[test]
    fn a_topic_given_twice_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.mcap");
        let t = at(&[0.0, 1.0]);
        let topic = Topic { name: "/j", trajectory: &t, effort: None };
        let e = write_topics(&path, &[topic, topic]).unwrap_err().to_string();
        assert!(e.ends_with("t.mcap: topic /j is given twice; a file holds each topic once"), "{e}");
        let ball = PointTopic { name: "/j", frame_id: "world", samples: &[[0.0; 4]] };
        let e = write_topics_and_points(&path, &[topic], &[ball], Durability::Synced).unwrap_err();
        assert!(e.to_string().contains("topic /j is given twice"), "{e}");
        assert!(!path.exists());
        let mut nan = at(&[0.0, 1.0]);
        nan.positions[(1, 0)] = f64::NAN;
        let e = write_with(&path, "/j", &nan, Durability::Synced).unwrap_err().to_string();
        assert!(e.contains("topic /j: sample 2: position of a is NaN; positions must be finite"), "{e}");
    }

    /// The files are chunked, zstd-compressed and indexed, with a header
    /// naming the ROS 2 profile and this library, and nothing that depends
    /// on when or where they were written.
    #[test]
    fn files_are_chunked_compressed_and_indexed() {
        let n = 6000;
        let q = DMatrix::from_fn(n, 4, |i, j| (i as f64 * 1e-3 * (j + 1) as f64).sin());
        let t = Trajectory::at_rate((1..=4).map(|j| format!("j{j}")).collect(), q.clone(), 480.0);
        let effort = q.map(|x| 2.0 * x);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.mcap");
        let topics = [
            Topic { name: "/joint_states", trajectory: &t, effort: None },
            Topic { name: "/motor_states", trajectory: &t, effort: Some(&effort) },
        ];
        write_topics(&path, &topics).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let mut header = None;
        let mut metadata = 0;
        for_each_record(&bytes, |r| {
            match r {
                mcap::records::Record::Header(h) => header = Some((h.profile, h.library)),
                mcap::records::Record::Metadata(_) | mcap::records::Record::Attachment { .. } => {
                    metadata += 1
                }
                _ => {}
            }
            Ok(())
        })
        .unwrap();
        assert_eq!(header, Some(("ros2".into(), concat!("phasemp ", env!("CARGO_PKG_VERSION")).into())));
        assert_eq!(metadata, 0);
        let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
        let stats = summary.stats.as_ref().unwrap();
        assert_eq!((stats.message_count, stats.channel_count, stats.schema_count), (2 * n as u64, 2, 1));
        assert_eq!(
            (stats.message_start_time, stats.message_end_time),
            (0, ((n - 1) as f64 / 480.0 * 1e9).round() as u64)
        );
        // 2 x 6000 messages of about 300 bytes: several chunks of about 1 MiB.
        assert!(summary.chunk_indexes.len() >= 3, "{} chunks", summary.chunk_indexes.len());
        for chunk in &summary.chunk_indexes {
            assert_eq!(chunk.compression, "zstd");
            assert!(chunk.uncompressed_size <= (1 << 20) + 1000, "{}", chunk.uncompressed_size);
            assert!(chunk.compressed_size < chunk.uncompressed_size / 2, "{chunk:?}");
            let indexes = summary.read_message_indexes(&bytes, chunk).unwrap();
            assert_eq!(indexes.len(), 2, "both channels indexed in every chunk");
        }
        let indexed: usize = summary
            .chunk_indexes
            .iter()
            .map(|c| summary.read_message_indexes(&bytes, c).unwrap().values().map(Vec::len).sum::<usize>())
            .sum();
        assert_eq!(indexed, 2 * n);
        // Every message and its effort read back through the mcap crate.
        let mut motor = 0;
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            let state = JointState::decode(&m.data).unwrap();
            let i = m.sequence as usize;
            assert_eq!(m.log_time, (t.times[i] * 1e9).round() as u64);
            assert_eq!(state.position, q.row(i).iter().copied().collect::<Vec<_>>());
            if m.channel.topic == "/motor_states" {
                assert_eq!(state.effort, effort.row(i).iter().copied().collect::<Vec<_>>());
                motor += 1;
            }
        }
        assert_eq!(motor, n);
    }
}
