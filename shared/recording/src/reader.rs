//! The reading side: [`Recording`], every message of a recording in typed vectors.

use crate::json::{
    self, read_with, BehaviorDef, CommandDef, DetectionDef, LinkDef, ResidualsDef, StateDef,
    TerrainDef,
};
use crate::{Channel, RecordingError, TopicCounts, RECORDER_METADATA};
use mcap::records::Record as McapRecord;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use proprio_bus::{
    BehaviorStatus, Command, Detection, LinkHealth, Residuals, State, TerrainEstimate,
};
use proprio_sim::TruthEvent;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// The largest record (or chunk, compressed or not) the reader accepts, bytes. The recorder's
/// chunks are 1 MiB; the limit keeps a corrupt length field from allocating without bound.
const RECORD_LIMIT: usize = 64 << 20;

/// Every record of an in-memory MCAP file, chunks unpacked, with every check the MCAP reader
/// has (chunk CRCs before a chunk's records are used, data and summary section CRCs, nothing
/// after the end magic) and a bound on record sizes. `mcap::read::ChunkFlattener` does the
/// same without the bound, and a corrupt chunk size then aborts the process on allocation.
struct Records<'a> {
    buf: &'a [u8],
    reader: LinearReader,
}

impl<'a> Records<'a> {
    fn new(buf: &'a [u8]) -> Self {
        let options = LinearReaderOptions::default()
            .with_check_finishes_after_end_magic(true)
            .with_prevalidate_chunk_crcs(true)
            .with_validate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_record_length_limit(RECORD_LIMIT);
        Self { buf, reader: LinearReader::new_with_options(options) }
    }

    fn next_record(&mut self) -> Option<mcap::McapResult<McapRecord<'static>>> {
        while let Some(event) = self.reader.next_event() {
            match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let len = need.min(self.buf.len());
                    self.reader.insert(len).copy_from_slice(&self.buf[..len]);
                    self.reader.notify_read(len);
                    self.buf = &self.buf[len..];
                }
                Ok(LinearReadEvent::Record { data, opcode }) => {
                    return Some(mcap::read::parse_record(opcode, data).map(|r| r.into_owned()));
                }
                Err(e) => return Some(Err(e)),
            }
        }
        None
    }
}

/// A recording loaded into memory: per channel, `(log time ns, message)` sorted by log time
/// (messages with equal log times keep their order in the file).
#[derive(Debug, Clone, Default)]
pub struct Recording {
    /// The file it was read from.
    pub path: PathBuf,
    pub states: Vec<(u64, State)>,
    pub commands: Vec<(u64, Command)>,
    pub residuals: Vec<(u64, Residuals)>,
    pub behavior: Vec<(u64, BehaviorStatus)>,
    pub link: Vec<(u64, LinkHealth)>,
    pub detections: Vec<(u64, Detection)>,
    /// The simulator's truth events (their log time is the event's).
    pub truth: Vec<(u64, TruthEvent)>,
    /// The staircase as the behavior felt it, at each change.
    pub terrain: Vec<(u64, TerrainEstimate)>,
    /// What the recorder said it wrote, per channel.
    written: TopicCounts,
    /// What the recorder said it dropped, per channel.
    dropped: TopicCounts,
    /// The `recorder` metadata record, as written.
    recorder_metadata: BTreeMap<String, String>,
}

impl Recording {
    /// Reads the recording at `path`.
    pub fn open(path: impl AsRef<Path>) -> Result<Recording, RecordingError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path)
            .map_err(|source| RecordingError::Read { path: path.to_path_buf(), source })?;
        Self::from_bytes(&bytes, path)
    }

    /// Reads a recording from memory; `name` is what errors call it.
    pub fn from_bytes(bytes: &[u8], name: impl Into<PathBuf>) -> Result<Recording, RecordingError> {
        let path = name.into();
        let mcap_err = |source| RecordingError::Mcap { path: path.clone(), source };
        let mut records = Records::new(bytes);
        let mut rec = Recording { path: path.clone(), ..Recording::default() };
        let mut topics: HashMap<u16, String> = HashMap::new();
        let mut metadata: Option<BTreeMap<String, String>> = None;
        let mut index = [0u64; Channel::ALL.len()];
        while let Some(record) = records.next_record() {
            match record.map_err(mcap_err)? {
                McapRecord::Channel(c) => {
                    topics.insert(c.id, c.topic);
                }
                McapRecord::Message { header, data } => {
                    let Some(topic) = topics.get(&header.channel_id) else {
                        return Err(mcap_err(mcap::McapError::UnknownChannel(
                            header.sequence,
                            header.channel_id,
                        )));
                    };
                    let Some(channel) = Channel::from_topic(topic) else {
                        // The recorder's own status, or a channel some other tool added.
                        continue;
                    };
                    let i = &mut index[channel.index()];
                    rec.decode(channel, header.log_time, &data).map_err(|source| {
                        RecordingError::Decode {
                            path: path.clone(),
                            topic: topic.clone(),
                            index: *i,
                            source,
                        }
                    })?;
                    *i += 1;
                }
                McapRecord::Metadata(m) if m.name == RECORDER_METADATA => {
                    metadata = Some(m.metadata);
                }
                _ => {}
            }
        }
        let Some(metadata) = metadata else {
            return Err(RecordingError::NoRecorderInfo { path });
        };
        for c in Channel::ALL {
            let count = |kind: &str| -> Result<u64, RecordingError> {
                let key = format!("{kind}.{}", c.name());
                let v = metadata.get(&key).ok_or_else(|| RecordingError::BadRecorderInfo {
                    path: path.clone(),
                    message: format!("no `{key}`"),
                })?;
                v.parse().map_err(|_| RecordingError::BadRecorderInfo {
                    path: path.clone(),
                    message: format!("`{key}` = `{v}` is not a count"),
                })
            };
            *rec.written.get_mut(c) = count("written")?;
            *rec.dropped.get_mut(c) = count("dropped")?;
            let found = index[c.index()];
            if found != rec.written.get(c) {
                return Err(RecordingError::Inconsistent {
                    path,
                    topic: c.topic(),
                    found,
                    written: rec.written.get(c),
                });
            }
        }
        rec.recorder_metadata = metadata;
        rec.states.sort_by_key(|m| m.0);
        rec.commands.sort_by_key(|m| m.0);
        rec.residuals.sort_by_key(|m| m.0);
        rec.behavior.sort_by_key(|m| m.0);
        rec.link.sort_by_key(|m| m.0);
        rec.detections.sort_by_key(|m| m.0);
        rec.truth.sort_by_key(|m| m.0);
        rec.terrain.sort_by_key(|m| m.0);
        Ok(rec)
    }

    fn decode(&mut self, channel: Channel, t: u64, data: &[u8]) -> serde_json::Result<()> {
        match channel {
            Channel::State => self.states.push((t, read_with!(StateDef, data)?)),
            Channel::Command => self.commands.push((t, read_with!(CommandDef, data)?)),
            Channel::Residuals => self.residuals.push((t, read_with!(ResidualsDef, data)?)),
            Channel::Behavior => self.behavior.push((t, read_with!(BehaviorDef, data)?)),
            Channel::Link => self.link.push((t, read_with!(LinkDef, data)?)),
            Channel::Detection => self.detections.push((t, read_with!(DetectionDef, data)?)),
            Channel::Truth => self.truth.push((t, json::read_truth(data)?)),
            Channel::Terrain => self.terrain.push((t, read_with!(TerrainDef, data)?)),
        }
        Ok(())
    }

    /// Messages the recorder dropped (queue full), per channel: non-zero means the recording
    /// is incomplete.
    pub fn dropped(&self) -> &TopicCounts {
        &self.dropped
    }

    /// Messages the recorder wrote, per channel (equal to the vectors' lengths).
    pub fn written(&self) -> &TopicCounts {
        &self.written
    }

    /// True when the recorder dropped nothing.
    pub fn is_complete(&self) -> bool {
        self.dropped.total() == 0
    }

    /// The recorder's metadata record as written (counts, `complete`, `capacity`,
    /// `overflow`, `log_time`).
    pub fn recorder_metadata(&self) -> &BTreeMap<String, String> {
        &self.recorder_metadata
    }
}
