//! rosbag2-compatible MCAP bags: a directory `NAME/` with `NAME.mcap` (profile `ros2`, message
//! encoding `cdr`, schemas `ros2msg` in rosbag2's layout, channel metadata
//! `offered_qos_profiles`, zstd chunks, a `rosbag2` metadata record) and `metadata.yaml`, so
//! `ros2 bag info/play`, Foxglove, rosbags and the Python mcap readers open it. Reading back:
//! what a bag holds, and the recovery of a file whose writer died before its footer.

use asv_msgs::TypeInfo;
use asv_msgs::topics::{Durability, Qos, Reliability};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Why a bag could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: {reason}")]
    Mcap { path: String, reason: String },
    #[error("{0} is neither a bag directory (with one .mcap file) nor an .mcap file")]
    NotABag(String),
    #[error("{0} already holds a bag; a recording is never overwritten: give another directory")]
    Exists(String),
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> BagError + '_ {
    move |source| BagError::Io {
        path: path.display().to_string(),
        source,
    }
}

fn mcap_err(path: &Path) -> impl Fn(mcap::McapError) -> BagError + '_ {
    move |e| BagError::Mcap {
        path: path.display().to_string(),
        reason: with_causes(&e),
    }
}

/// An error with its causes: "I/O error from writing...: No space left on device (os error 28)".
pub fn with_causes(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let more = c.to_string();
        if !text.contains(&more) {
            text = format!("{text}: {more}");
        }
        cause = c.source();
    }
    text
}

/// A topic of a bag: name, type, QoS and how many messages it holds.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TopicCount {
    pub name: String,
    /// `pkg/msg/Type`.
    pub type_name: String,
    pub count: u64,
    /// rosbag2's `offered_qos_profiles` (YAML text).
    #[serde(skip)]
    pub qos_yaml: String,
    /// `RIHS01_...` type hash (empty if the bag has none).
    pub type_hash: String,
}

/// The QoS profile as rosbag2 (Jazzy) writes it in `offered_qos_profiles`: integer enums.
pub fn qos_yaml(q: Qos) -> String {
    let reliability = match q.reliability {
        Reliability::Reliable => 1,
        Reliability::BestEffort => 2,
    };
    let durability = match q.durability {
        Durability::TransientLocal => 1,
        Durability::Volatile => 2,
    };
    let infinite = "\n    sec: 9223372036\n    nsec: 854775807";
    format!(
        "- history: 1\n  depth: {}\n  reliability: {reliability}\n  durability: {durability}\n  \
         deadline:{infinite}\n  lifespan:{infinite}\n  liveliness: 1\n  \
         liveliness_lease_duration:{infinite}\n  avoid_ros_namespace_conventions: false",
        q.depth
    )
}

/// Writes one bag. Messages go into zstd chunks; [`BagWriter::close_chunk`] ends the chunk in
/// progress, so that a writer killed without warning loses only what came after it.
pub struct BagWriter {
    dir: PathBuf,
    file: PathBuf,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    channels: Vec<(u16, TopicCount)>,
    first_ns: Option<u64>,
    last_ns: u64,
    sequence: u32,
}

impl BagWriter {
    /// Creates the bag directory `dir` (which must not hold a bag yet) and its MCAP file.
    pub fn create(dir: &Path) -> Result<Self, BagError> {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let holds_bag = std::fs::read_dir(dir).map_err(io(dir))?.any(|e| {
            e.is_ok_and(|e| {
                let name = e.file_name();
                let name = name.to_string_lossy();
                name.ends_with(".mcap") || name == "metadata.yaml"
            })
        });
        if holds_bag {
            return Err(BagError::Exists(dir.display().to_string()));
        }
        let name = dir
            .file_name()
            .map_or_else(|| "bag".to_owned(), |n| n.to_string_lossy().into_owned());
        let file = dir.join(format!("{name}.mcap"));
        let out = File::create_new(&file).map_err(io(&file))?;
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library("asv (mcap 0.26)")
            .compression(Some(mcap::Compression::Zstd))
            // Large enough never to end a chunk by itself between the recorder's 1 s closes.
            .chunk_size(Some(64 * 1024 * 1024))
            .create(BufWriter::new(out))
            .map_err(mcap_err(&file))?;
        Ok(BagWriter {
            dir: dir.to_path_buf(),
            file,
            writer: Some(writer),
            channels: Vec::new(),
            first_ns: None,
            last_ns: 0,
            sequence: 0,
        })
    }

    fn writer(&mut self) -> Result<&mut mcap::Writer<BufWriter<File>>, BagError> {
        let path = self.file.display().to_string();
        self.writer.as_mut().ok_or(BagError::Mcap {
            path,
            reason: "the bag is already finished".into(),
        })
    }

    /// The MCAP file.
    pub fn path(&self) -> &Path {
        &self.file
    }

    /// Adds a topic; returns its channel id for [`BagWriter::write`].
    pub fn add_topic(&mut self, name: &str, info: &TypeInfo, qos: Qos) -> Result<u16, BagError> {
        let file = self.file.clone();
        let qos_text = qos_yaml(qos);
        let type_hash = asv_msgs::hash::rihs01(info).map_err(|e| BagError::Mcap {
            path: file.display().to_string(),
            reason: e.to_string(),
        })?;
        let w = self.writer()?;
        let schema = w
            .add_schema(&info.ros_name(), "ros2msg", info.schema_text().as_bytes())
            .map_err(mcap_err(&file))?;
        let mut metadata = BTreeMap::new();
        metadata.insert("offered_qos_profiles".to_owned(), qos_text.clone());
        metadata.insert("topic_type_hash".to_owned(), type_hash.clone());
        let channel = w
            .add_channel(schema, name, "cdr", &metadata)
            .map_err(mcap_err(&file))?;
        self.channels.push((
            channel,
            TopicCount {
                name: name.to_owned(),
                type_name: info.ros_name(),
                count: 0,
                qos_yaml: qos_text,
                type_hash,
            },
        ));
        Ok(channel)
    }

    /// Writes one message: `data` is its CDR (with the encapsulation header), `log_ns` the
    /// receive time, `publish_ns` the send time [ns since the epoch].
    pub fn write(
        &mut self,
        channel: u16,
        log_ns: u64,
        publish_ns: u64,
        data: &[u8],
    ) -> Result<(), BagError> {
        let file = self.file.clone();
        let sequence = self.sequence;
        self.writer()?
            .write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: channel,
                    sequence,
                    log_time: log_ns,
                    publish_time: publish_ns,
                },
                data,
            )
            .map_err(mcap_err(&file))?;
        self.sequence = self.sequence.wrapping_add(1);
        self.first_ns = Some(self.first_ns.map_or(log_ns, |f| f.min(log_ns)));
        self.last_ns = self.last_ns.max(log_ns);
        if let Some((_, t)) = self.channels.iter_mut().find(|(c, _)| *c == channel) {
            t.count += 1;
        }
        Ok(())
    }

    /// Ends the chunk in progress and pushes it to the file.
    pub fn close_chunk(&mut self) -> Result<(), BagError> {
        let file = self.file.clone();
        let w = self.writer()?;
        w.flush().map_err(mcap_err(&file))
    }

    /// A metadata record (`name`: key -> value), e.g. the run's parameters and revision.
    pub fn metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), BagError> {
        let file = self.file.clone();
        self.writer()?
            .write_metadata(&mcap::records::Metadata {
                name: name.to_owned(),
                metadata: entries,
            })
            .map_err(mcap_err(&file))
    }

    /// Each channel's topic.
    pub fn channel_topics(&self) -> BTreeMap<u16, String> {
        self.channels
            .iter()
            .map(|(c, t)| (*c, t.name.clone()))
            .collect()
    }

    /// Message counts so far.
    pub fn topics(&self) -> Vec<TopicCount> {
        self.channels.iter().map(|(_, t)| t.clone()).collect()
    }

    /// Writes the `rosbag2` metadata record, the summary and footer, and `metadata.yaml`.
    pub fn finish(mut self) -> Result<Vec<TopicCount>, BagError> {
        let topics = self.topics();
        let file_name = self
            .file
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        let yaml = metadata_yaml(
            &file_name,
            self.first_ns.unwrap_or(0),
            self.last_ns,
            &topics,
        );
        let mut record = BTreeMap::new();
        record.insert("serialized_metadata".to_owned(), yaml.clone());
        self.metadata("rosbag2", record)?;
        let file = self.file.clone();
        let mut w = self.writer.take().ok_or(BagError::Mcap {
            path: file.display().to_string(),
            reason: "the bag is already finished".into(),
        })?;
        w.finish().map_err(mcap_err(&file))?;
        let mut inner = w.into_inner();
        inner.flush().map_err(io(&file))?;
        let meta = self.dir.join("metadata.yaml");
        std::fs::write(&meta, yaml).map_err(io(&meta))?;
        Ok(topics)
    }
}

/// rosbag2's `metadata.yaml` (version 8, what Jazzy writes) for one MCAP file.
pub fn metadata_yaml(file_name: &str, start_ns: u64, end_ns: u64, topics: &[TopicCount]) -> String {
    let total: u64 = topics.iter().map(|t| t.count).sum();
    let duration = end_ns.saturating_sub(start_ns);
    let mut out =
        String::from("rosbag2_bagfile_information:\n  version: 8\n  storage_identifier: mcap\n");
    out.push_str(&format!(
        "  duration:\n    nanoseconds: {duration}\n  starting_time:\n    nanoseconds_since_epoch: {start_ns}\n  message_count: {total}\n  topics_with_message_count:\n"
    ));
    for t in topics {
        out.push_str(&format!(
            "    - topic_metadata:\n        name: {}\n        type: {}\n        serialization_format: cdr\n        offered_qos_profiles: \"{}\"\n        type_description_hash: {}\n      message_count: {}\n",
            t.name,
            t.type_name,
            t.qos_yaml.replace('\n', "\\n"),
            if t.type_hash.is_empty() { "\"\"" } else { &t.type_hash },
            t.count
        ));
    }
    out.push_str(&format!(
        "  compression_format: \"\"\n  compression_mode: \"\"\n  relative_file_paths:\n    - {file_name}\n  files:\n    - path: {file_name}\n      starting_time:\n        nanoseconds_since_epoch: {start_ns}\n      duration:\n        nanoseconds: {duration}\n      message_count: {total}\n  custom_data: ~\n  ros_distro: jazzy\n"
    ));
    out
}

/// The MCAP file of a bag given as a directory or a file.
pub fn mcap_file(bag: &Path) -> Result<PathBuf, BagError> {
    if bag.is_file() {
        return Ok(bag.to_path_buf());
    }
    if bag.is_dir() {
        let mut files: Vec<PathBuf> = std::fs::read_dir(bag)
            .map_err(io(bag))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
            .collect();
        files.sort();
        if files.len() == 1 {
            return Ok(files.remove(0));
        }
    }
    Err(BagError::NotABag(bag.display().to_string()))
}

/// One message read back.
#[derive(Debug, Clone)]
pub struct BagMessage {
    pub topic: String,
    pub type_name: String,
    pub log_ns: u64,
    pub publish_ns: u64,
    pub data: Vec<u8>,
}

/// What a bag holds, as far as it can be read.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BagReport {
    pub file: String,
    pub size_bytes: u64,
    /// False when the file has no footer (its writer died): only a linear read recovers it.
    pub complete: bool,
    /// Why reading stopped early (a corrupt or cut chunk), if it did.
    pub damage: Option<String>,
    pub start_ns: u64,
    pub end_ns: u64,
    pub topics: Vec<TopicCount>,
    /// Metadata records: name -> entries.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
}

impl BagReport {
    pub fn messages(&self) -> u64 {
        self.topics.iter().map(|t| t.count).sum()
    }
}

/// Reads every message that can be read, in file order, calling `each` on it.
pub fn read(bag: &Path, each: impl FnMut(&BagMessage)) -> Result<BagReport, BagError> {
    let path = mcap_file(bag)?;
    let bytes = std::fs::read(&path).map_err(io(&path))?;
    read_bytes(&bytes, &path, each)
}

/// [`read`] on the bytes of an MCAP file (`path` names it in errors and the report).
pub fn read_bytes(
    bytes: &[u8],
    path: &Path,
    mut each: impl FnMut(&BagMessage),
) -> Result<BagReport, BagError> {
    if !bytes.starts_with(mcap::MAGIC) {
        return Err(BagError::Mcap {
            path: path.display().to_string(),
            reason: "not an MCAP file (no MCAP magic at its start)".into(),
        });
    }
    let complete = bytes.len() >= 2 * mcap::MAGIC.len() && bytes.ends_with(mcap::MAGIC);
    let mut topics: Vec<TopicCount> = Vec::new();
    let (mut start, mut end) = (u64::MAX, 0u64);
    // Chunks that claim an absurd size would make the decoder try to allocate it: read only up to
    // the first such chunk.
    let (usable, mut damage) = sane_prefix(bytes);
    // Chunk CRCs checked: flipped bytes inside a compressed chunk can still decompress, to
    // wrong messages.
    let stream = mcap::MessageStream::new_with_options(
        &bytes[..usable],
        mcap::read::Options::IgnoreEndMagic | mcap::read::Options::ValidateChunkCrcs,
    )
    .map_err(mcap_err(path))?;
    let mut stream = stream.fuse();
    loop {
        // The MCAP decoder may panic on input it does not expect (an overflowing length in a debug
        // build): that is damage of the file, not a crash of the reader.
        let next = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| stream.next()));
        let m = match next {
            Ok(Some(Ok(m))) => m,
            Ok(None) => break,
            Ok(Some(Err(e))) => {
                damage.get_or_insert_with(|| e.to_string());
                break;
            }
            Err(_) => {
                damage
                    .get_or_insert_with(|| "the MCAP decoder failed on a malformed record".into());
                break;
            }
        };
        let type_name = m
            .channel
            .schema
            .as_ref()
            .map_or_else(String::new, |s| s.name.clone());
        count_message(&mut topics, &m.channel, &type_name);
        start = start.min(m.log_time);
        end = end.max(m.log_time);
        each(&BagMessage {
            topic: m.channel.topic.clone(),
            type_name,
            log_ns: m.log_time,
            publish_ns: m.publish_time,
            data: m.data.into_owned(),
        });
    }
    let metadata = metadata_records(&bytes[..usable]);
    Ok(BagReport {
        file: path.display().to_string(),
        size_bytes: bytes.len() as u64,
        complete,
        damage,
        start_ns: if start == u64::MAX { 0 } else { start },
        end_ns: end,
        topics,
        metadata,
    })
}

/// Counts a message of `channel` in `topics` (a new topic with its type, QoS and type hash).
fn count_message(topics: &mut Vec<TopicCount>, channel: &mcap::Channel, type_name: &str) {
    match topics.iter_mut().find(|t| t.name == channel.topic) {
        Some(t) => t.count += 1,
        None => topics.push(TopicCount {
            name: channel.topic.clone(),
            type_name: type_name.to_owned(),
            count: 1,
            qos_yaml: channel
                .metadata
                .get("offered_qos_profiles")
                .cloned()
                .unwrap_or_default(),
            type_hash: channel
                .metadata
                .get("topic_type_hash")
                .cloned()
                .unwrap_or_default(),
        }),
    }
}

/// The metadata records of `bytes`, by name. They are top-level records: a linear pass finds
/// them even in a cut file, up to the first record that does not parse.
fn metadata_records(bytes: &[u8]) -> BTreeMap<String, BTreeMap<String, String>> {
    let mut metadata = BTreeMap::new();
    let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let Ok(records) = mcap::read::LinearReader::new_with_options(
            bytes,
            enumset::EnumSet::only(mcap::read::Options::IgnoreEndMagic),
        ) else {
            return;
        };
        for r in records {
            match r {
                Ok(mcap::records::Record::Metadata(md)) => {
                    metadata.insert(md.name, md.metadata);
                }
                Ok(_) => {}
                Err(_) => break,
            }
        }
    }));
    metadata
}

/// Largest decompressed chunk believed (our writer closes chunks far below it).
const MAX_CHUNK_BYTES: u64 = 512 * 1024 * 1024;

/// `Err` if a record in `buf` (the first bytes of a chunk of `total` bytes) is not framed within
/// the chunk (opcode, u64 length, content).
fn framed(buf: &[u8], total: usize) -> Result<(), String> {
    let mut at = 0usize;
    while at + 9 <= buf.len() {
        let len = u64::from_le_bytes(buf[at + 1..at + 9].try_into().unwrap_or([0; 8]));
        match usize::try_from(len)
            .ok()
            .and_then(|l| (at + 9).checked_add(l))
        {
            Some(next) if next <= total => at = next,
            _ => {
                return Err(format!(
                    "a record at byte {at} claims {len} bytes, past the chunk's end"
                ));
            }
        }
    }
    Ok(())
}

/// The length of the prefix of an MCAP file whose chunks are believable: whole, of a declared size
/// within bounds, and (for uncompressed and zstd chunks, the ones we write) with records framed
/// within the chunk once decompressed. The MCAP decoder allocates whatever a record claims, so a
/// corrupt chunk must stop the reading before it reaches the decoder; a chunk cut by the end of
/// the file (a writer killed while writing it) is left out whole. Returns why it ends early.
fn sane_prefix(bytes: &[u8]) -> (usize, Option<String>) {
    const CHUNK: u8 = 0x06;
    const ATTACHMENT: u8 = 0x09;
    let mut at = mcap::MAGIC.len();
    while at < bytes.len() {
        if bytes.len() - at == mcap::MAGIC.len() && bytes[at..].starts_with(mcap::MAGIC) {
            break; // the closing magic
        }
        let Some(len) = u64_at(bytes, at + 1) else {
            return (
                at,
                Some(format!(
                    "the record at byte {at} is cut by the end of the file"
                )),
            );
        };
        let content = at + 9;
        let end = usize::try_from(len)
            .ok()
            .and_then(|l| content.checked_add(l));
        if end.is_none_or(|e| e > bytes.len()) {
            return (
                at,
                Some(format!(
                    "the record at byte {at} claims {len} bytes, past the end of the file"
                )),
            );
        }
        if bytes[at] == ATTACHMENT && !attachment_framed(bytes, content, end) {
            return (
                at,
                Some(format!("the attachment at byte {at} is malformed")),
            );
        }
        if bytes[at] == CHUNK {
            match chunk_sane(bytes, at, content, len) {
                Chunk::Sane => {}
                Chunk::Unreadable => break,
                Chunk::Bad(why) => return (at, Some(why)),
            }
        }
        match end {
            Some(next) => at = next,
            None => break,
        }
    }
    (bytes.len(), None)
}

/// The little-endian u64 at byte `at` of `bytes`, if it is there.
fn u64_at(bytes: &[u8], at: usize) -> Option<u64> {
    bytes
        .get(at..at.checked_add(8)?)
        .map(|b| u64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
}

/// The little-endian u32 at byte `at` of `bytes`, if it is there.
fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    bytes
        .get(at..at.checked_add(4)?)
        .map(|b| u32::from_le_bytes(b.try_into().unwrap_or([0; 4])))
}

/// Whether the attachment whose content starts at `content` ends where its record does (`end`):
/// log time, create time, name, media type, data (u64 + bytes), crc, all inside it.
fn attachment_framed(bytes: &[u8], content: usize, end: Option<usize>) -> bool {
    let str_end = |from: usize| -> Option<usize> {
        from.checked_add(4)?
            .checked_add(u32_at(bytes, from)? as usize)
    };
    str_end(content + 16)
        .and_then(str_end)
        .and_then(|d| {
            d.checked_add(8)?
                .checked_add(usize::try_from(u64_at(bytes, d)?).ok()?)?
                .checked_add(4)
        })
        .is_some_and(|e| Some(e) == end)
}

/// What a chunk record is, to [`sane_prefix`].
enum Chunk {
    Sane,
    /// Too short to hold its compression's name: the reading stops before it, silently.
    Unreadable,
    /// Why the reading must stop before it.
    Bad(String),
}

/// Whether the chunk record at `at` (its content from `content`, `len` bytes) is believable: its
/// declared size within bounds and, uncompressed or zstd, its records framed within it.
fn chunk_sane(bytes: &[u8], at: usize, content: usize, len: u64) -> Chunk {
    let bad = |why: String| Chunk::Bad(format!("the chunk at byte {at} is corrupt: {why}"));
    // start time, end time, uncompressed size, crc, compression (string), records (u64 + bytes)
    let claimed = u64_at(bytes, content + 16).unwrap_or(0);
    if claimed > MAX_CHUNK_BYTES.min(len.saturating_mul(1000).saturating_add(1 << 20)) {
        return bad(format!("it claims {claimed} bytes uncompressed from {len}"));
    }
    let Some(clen) = u32_at(bytes, content + 28).map(|c| c as usize) else {
        return Chunk::Unreadable;
    };
    let compression = bytes.get(content + 32..content + 32 + clen).unwrap_or(&[]);
    let records_at = content + 32 + clen + 8;
    let records_len = u64_at(bytes, content + 32 + clen)
        .and_then(|l| usize::try_from(l).ok())
        .unwrap_or(usize::MAX);
    let Some(records) = records_at
        .checked_add(records_len)
        .and_then(|e| bytes.get(records_at..e))
    else {
        return Chunk::Bad(format!(
            "the chunk at byte {at} is cut by the end of the file"
        ));
    };
    let checked = match compression {
        b"" => framed(records, records.len()),
        b"zstd" => zstd::bulk::decompress(records, claimed as usize)
            .map_err(|e| format!("zstd: {e}"))
            .and_then(|plain| {
                if plain.len() as u64 == claimed {
                    framed(&plain, plain.len())
                } else {
                    Err(format!(
                        "{} bytes decompressed, {claimed} declared",
                        plain.len()
                    ))
                }
            }),
        _ => Ok(()),
    };
    match checked {
        Ok(()) => Chunk::Sane,
        Err(why) => bad(why),
    }
}

/// Rewrites what can be read of a damaged bag (no footer, a cut chunk) into a complete one in
/// `out` (a new bag directory). Returns the report of the damaged file.
pub fn recover(bag: &Path, out: &Path, types: &[&'static TypeInfo]) -> Result<BagReport, BagError> {
    let mut messages = Vec::new();
    let report = read(bag, |m| messages.push(m.clone()))?;
    let mut w = BagWriter::create(out)?;
    let mut ids: BTreeMap<String, u16> = BTreeMap::new();
    for t in &report.topics {
        let Some(info) = types.iter().find(|i| i.ros_name() == t.type_name) else {
            return Err(BagError::Mcap {
                path: report.file.clone(),
                reason: format!("topic {} has the unknown type {}", t.name, t.type_name),
            });
        };
        let qos = qos_from_yaml(&t.qos_yaml);
        ids.insert(t.name.clone(), w.add_topic(&t.name, info, qos)?);
    }
    // The run's metadata (its parameters and seed) comes along; `finish` writes rosbag2's anew.
    for (name, entries) in &report.metadata {
        if name != "rosbag2" {
            w.metadata(name, entries.clone())?;
        }
    }
    for m in &messages {
        if let Some(&id) = ids.get(&m.topic) {
            w.write(id, m.log_ns, m.publish_ns, &m.data)?;
        }
    }
    w.finish()?;
    Ok(report)
}

/// The QoS in an `offered_qos_profiles` text (reliable volatile depth 10 where it says nothing).
pub fn qos_from_yaml(text: &str) -> Qos {
    let field = |key: &str| -> Option<u32> {
        text.lines()
            .find_map(|l| {
                l.trim()
                    .trim_start_matches("- ")
                    .strip_prefix(&format!("{key}: "))
            })
            .and_then(|v| v.trim().parse().ok())
    };
    Qos {
        reliability: if field("reliability") == Some(2) {
            Reliability::BestEffort
        } else {
            Reliability::Reliable
        },
        durability: if field("durability") == Some(1) {
            Durability::TransientLocal
        } else {
            Durability::Volatile
        },
        depth: field("depth").unwrap_or(10),
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use asv_msgs::RosMessage;
    use asv_msgs::msg::Observation;

    fn obs(i: u64) -> Vec<u8> {
        Observation {
            sequence: i,
            value: 0.25,
            ..Default::default()
        }
        .to_cdr()
        .unwrap()
    }

    fn observations(w: &mut BagWriter) -> u16 {
        w.add_topic(
            "/asv/observations",
            &asv_msgs::msg::OBSERVATION,
            asv_msgs::topics::OBSERVATIONS.qos,
        )
        .unwrap()
    }

    #[test]
    fn a_bag_reads_back_and_a_cut_one_is_recovered() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("run1");
        let mut w = BagWriter::create(&dir).unwrap();
        let ch = observations(&mut w);
        for i in 0..10 {
            w.write(ch, 1_000 + i, 900 + i, &obs(i)).unwrap();
        }
        w.close_chunk().unwrap();
        let topics = w.finish().unwrap();
        assert_eq!(topics[0].count, 10);
        let mut seen = Vec::new();
        let r = read(&dir, |m| {
            seen.push(Observation::from_cdr(&m.data).unwrap().sequence)
        })
        .unwrap();
        assert!(r.complete && r.damage.is_none());
        assert_eq!(seen, (0..10).collect::<Vec<_>>());
        assert_eq!((r.start_ns, r.end_ns), (1_000, 1_009));
        assert!(r.metadata["rosbag2"]["serialized_metadata"].contains("message_count: 10"));
        assert_eq!(
            qos_from_yaml(&r.topics[0].qos_yaml),
            asv_msgs::topics::OBSERVATIONS.qos
        );
        let yaml = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
        assert!(
            yaml.contains("relative_file_paths:\n    - run1.mcap"),
            "{yaml}"
        );
        // A second bag in the same directory is refused; the first is untouched.
        let size = std::fs::metadata(dir.join("run1.mcap")).unwrap().len();
        let err = BagWriter::create(&dir).err().unwrap().to_string();
        assert!(
            err.contains("run1") && err.contains("already holds a bag"),
            "{err}"
        );
        assert_eq!(
            std::fs::metadata(dir.join("run1.mcap")).unwrap().len(),
            size
        );

        // A writer that dies: the closed chunk survives, the open one is lost.
        let dir2 = tmp.path().join("run2");
        let mut w = BagWriter::create(&dir2).unwrap();
        let run = BTreeMap::from([("seed".to_owned(), "7".to_owned())]);
        w.metadata("asv_run", run.clone()).unwrap();
        let ch = observations(&mut w);
        for i in 0..5 {
            w.write(ch, i, i, &obs(i)).unwrap();
        }
        w.close_chunk().unwrap();
        w.write(ch, 5, 5, &obs(5)).unwrap();
        let file = w.path().to_path_buf();
        std::mem::forget(w); // no footer, as after SIGKILL
        let r = read(&file, |_| {}).unwrap();
        assert!(!r.complete);
        assert_eq!(r.messages(), 5);
        let fixed = tmp.path().join("run2_recovered");
        recover(&file, &fixed, &asv_msgs::all_types()).unwrap();
        let r = read(&fixed, |_| {}).unwrap();
        assert!(r.complete && r.messages() == 5);
        assert_eq!(r.metadata["asv_run"], run, "the run's metadata is kept");
        assert!(r.metadata["rosbag2"]["serialized_metadata"].contains("message_count: 5"));

        // Not a bag at all.
        let junk = tmp.path().join("junk.mcap");
        std::fs::write(&junk, b"hello").unwrap();
        let err = read(&junk, |_| {}).unwrap_err().to_string();
        assert!(
            err.contains("not an MCAP file") && err.contains("junk.mcap"),
            "{err}"
        );
    }
}
