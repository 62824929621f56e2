//! The writing side: [`Recorder`] (owns the writer thread), [`RecorderHandle`] (cheap to clone
//! and push into from any thread), and the writer thread's loop. See the crate docs for the
//! lifecycle.

use crate::json::{
    self, write_with, BehaviorDef, CommandDef, DetectionDef, LinkDef, ResidualsDef, StateDef,
    TerrainDef,
};
use crate::{Channel, RecordingError, RECORDER_METADATA, RECORDER_TOPIC};
use crossbeam_queue::ArrayQueue;
use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};
use proprio_bus::{
    BehaviorStatus, Command, Detection, LinkHealth, Residuals, State, TerrainEstimate,
};
use proprio_sim::TruthEvent;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What a push does when the queue is full.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Overflow {
    /// Drop the message and count it (per channel); never block. For real-time runs.
    Drop,
    /// Spin, then yield, until there is room: record everything. For offline and lockstep
    /// runs, which go faster than real time. (Should the writer thread have stopped — a write
    /// error — the push drops and counts instead of waiting forever.)
    Block,
}

impl Overflow {
    pub const fn name(self) -> &'static str {
        match self {
            Overflow::Drop => "drop",
            Overflow::Block => "block",
        }
    }
}

/// How a [`Recorder`] queues and writes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecorderConfig {
    /// Queue capacity, records (at least 1). At 1 kHz with five channels, 16384 holds about
    /// 3 s of a stalled disk.
    pub capacity: usize,
    pub overflow: Overflow,
    /// How often the writer writes a `/recorder` status message.
    pub status_period: Duration,
    /// How long the writer sleeps when it finds the queue empty.
    pub poll_interval: Duration,
}

impl Default for RecorderConfig {
    fn default() -> Self {
        Self {
            capacity: 16384,
            overflow: Overflow::Drop,
            status_period: Duration::from_secs(1),
            poll_interval: Duration::from_millis(1),
        }
    }
}

impl RecorderConfig {
    /// A queue of `capacity` records with `overflow`, the default periods.
    pub fn new(capacity: usize, overflow: Overflow) -> Self {
        Self { capacity, overflow, ..Self::default() }
    }

    /// The default with `overflow`.
    pub fn with_overflow(overflow: Overflow) -> Self {
        Self { overflow, ..Self::default() }
    }
}

/// One message to record: its log time in ns (see the crate docs) and the payload, by value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Record {
    State(u64, State),
    Command(u64, Command),
    Residuals(u64, Residuals),
    Behavior(u64, BehaviorStatus),
    Link(u64, LinkHealth),
    Detection(u64, Detection),
    Truth(u64, TruthEvent),
    Terrain(u64, TerrainEstimate),
}

impl Record {
    pub fn channel(&self) -> Channel {
        match self {
            Record::State(..) => Channel::State,
            Record::Command(..) => Channel::Command,
            Record::Residuals(..) => Channel::Residuals,
            Record::Behavior(..) => Channel::Behavior,
            Record::Link(..) => Channel::Link,
            Record::Detection(..) => Channel::Detection,
            Record::Truth(..) => Channel::Truth,
            Record::Terrain(..) => Channel::Terrain,
        }
    }

    pub fn log_ns(&self) -> u64 {
        match *self {
            Record::State(t, _)
            | Record::Command(t, _)
            | Record::Residuals(t, _)
            | Record::Behavior(t, _)
            | Record::Link(t, _)
            | Record::Detection(t, _)
            | Record::Truth(t, _)
            | Record::Terrain(t, _) => t,
        }
    }

    /// The MCAP publish time: the host clock the payload carries, else the log time.
    fn publish_ns(&self) -> u64 {
        match self {
            Record::State(_, s) => s.received_ns,
            Record::Command(_, c) => c.computed_ns,
            Record::Residuals(_, r) => r.time_ns,
            Record::Behavior(_, b) => b.time_ns,
            Record::Terrain(_, t) => t.time_ns,
            Record::Link(t, _) | Record::Detection(t, _) | Record::Truth(t, _) => *t,
        }
    }
}

/// A count per channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TopicCounts {
    pub state: u64,
    pub command: u64,
    pub residuals: u64,
    pub behavior: u64,
    pub link: u64,
    pub detection: u64,
    pub truth: u64,
    /// Absent from recordings made before the topic existed.
    #[serde(default)]
    pub terrain: u64,
}

impl TopicCounts {
    pub fn get(&self, c: Channel) -> u64 {
        match c {
            Channel::State => self.state,
            Channel::Command => self.command,
            Channel::Residuals => self.residuals,
            Channel::Behavior => self.behavior,
            Channel::Link => self.link,
            Channel::Detection => self.detection,
            Channel::Truth => self.truth,
            Channel::Terrain => self.terrain,
        }
    }

    pub fn get_mut(&mut self, c: Channel) -> &mut u64 {
        match c {
            Channel::State => &mut self.state,
            Channel::Command => &mut self.command,
            Channel::Residuals => &mut self.residuals,
            Channel::Behavior => &mut self.behavior,
            Channel::Link => &mut self.link,
            Channel::Detection => &mut self.detection,
            Channel::Truth => &mut self.truth,
            Channel::Terrain => &mut self.terrain,
        }
    }

    /// The sum over all channels.
    pub fn total(&self) -> u64 {
        Channel::ALL.iter().map(|c| self.get(*c)).sum()
    }

    fn from_atomics(a: &[AtomicU64; Channel::ALL.len()]) -> Self {
        let mut out = Self::default();
        for c in Channel::ALL {
            *out.get_mut(c) = a[c.index()].load(Ordering::Relaxed);
        }
        out
    }
}

/// What a finished recorder wrote and dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct RecorderStats {
    pub written: TopicCounts,
    pub dropped: TopicCounts,
}

/// State shared by the producers and the writer thread.
struct Shared {
    queue: ArrayQueue<Record>,
    overflow: Overflow,
    dropped: [AtomicU64; Channel::ALL.len()],
    /// Set by `finish`: drain what is left, then stop.
    finishing: AtomicBool,
    /// Set by the writer when it takes no more records (finished or failed): pushes drop.
    closed: AtomicBool,
}

/// A producer's end of a [`Recorder`]: cheap to clone, `Send`, pushes allocate nothing.
#[derive(Clone)]
pub struct RecorderHandle {
    shared: Arc<Shared>,
}

impl std::fmt::Debug for RecorderHandle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RecorderHandle")
            .field("capacity", &self.shared.queue.capacity())
            .field("queued", &self.shared.queue.len())
            .field("overflow", &self.shared.overflow)
            .finish()
    }
}

/// Spins before yielding, in [`Overflow::Block`].
const SPINS_BEFORE_YIELD: u32 = 64;

impl RecorderHandle {
    /// Queues `record`; false if it was dropped (queue full in [`Overflow::Drop`], or the
    /// recorder closed). Never allocates; in [`Overflow::Drop`] never blocks.
    pub fn push(&self, record: Record) -> bool {
        let s = &*self.shared;
        let mut record = record;
        let mut spins = 0u32;
        loop {
            if s.closed.load(Ordering::Acquire) {
                break;
            }
            match s.queue.push(record) {
                Ok(()) => return true,
                Err(back) => {
                    if s.overflow == Overflow::Drop {
                        break;
                    }
                    record = back;
                    if spins < SPINS_BEFORE_YIELD {
                        spins += 1;
                        std::hint::spin_loop();
                    } else {
                        std::thread::yield_now();
                    }
                }
            }
        }
        s.dropped[record.channel().index()].fetch_add(1, Ordering::Relaxed);
        false
    }

    pub fn state(&self, log_ns: u64, s: &State) -> bool {
        self.push(Record::State(log_ns, *s))
    }

    pub fn command(&self, log_ns: u64, c: &Command) -> bool {
        self.push(Record::Command(log_ns, *c))
    }

    pub fn residuals(&self, log_ns: u64, r: &Residuals) -> bool {
        self.push(Record::Residuals(log_ns, *r))
    }

    pub fn behavior(&self, log_ns: u64, b: &BehaviorStatus) -> bool {
        self.push(Record::Behavior(log_ns, *b))
    }

    pub fn link(&self, log_ns: u64, l: &LinkHealth) -> bool {
        self.push(Record::Link(log_ns, *l))
    }

    pub fn detection(&self, log_ns: u64, d: &Detection) -> bool {
        self.push(Record::Detection(log_ns, *d))
    }

    pub fn truth(&self, log_ns: u64, e: &TruthEvent) -> bool {
        self.push(Record::Truth(log_ns, *e))
    }

    pub fn terrain(&self, log_ns: u64, t: &TerrainEstimate) -> bool {
        self.push(Record::Terrain(log_ns, *t))
    }

    /// Messages dropped so far, per channel.
    pub fn dropped(&self) -> TopicCounts {
        TopicCounts::from_atomics(&self.shared.dropped)
    }
}

/// Records a run into an MCAP file; owns the writer thread. `Send`; push through it directly
/// or through [`Recorder::handle`]s.
pub struct Recorder {
    handle: RecorderHandle,
    writer: Option<JoinHandle<Result<TopicCounts, RecordingError>>>,
    path: PathBuf,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder").field("path", &self.path).field("handle", &self.handle).finish()
    }
}

impl Recorder {
    /// Creates (truncates) `path` and starts the writer thread.
    pub fn create(
        path: impl AsRef<Path>,
        config: RecorderConfig,
    ) -> Result<Recorder, RecordingError> {
        let path = path.as_ref().to_path_buf();
        check(&path, &config)?;
        let file = File::create(&path)
            .map_err(|source| RecordingError::Create { path: path.clone(), source })?;
        Self::to_writer(BufWriter::new(file), path, config)
    }

    /// Records into any seekable sink; `name` is what errors call it.
    pub fn to_writer<W: Write + Seek + Send + 'static>(
        sink: W,
        name: impl Into<PathBuf>,
        config: RecorderConfig,
    ) -> Result<Recorder, RecordingError> {
        let path = name.into();
        check(&path, &config)?;
        let shared = Arc::new(Shared {
            queue: ArrayQueue::new(config.capacity),
            overflow: config.overflow,
            dropped: Default::default(),
            finishing: AtomicBool::new(false),
            closed: AtomicBool::new(false),
        });
        let thread_shared = Arc::clone(&shared);
        let thread_path = path.clone();
        let writer = std::thread::Builder::new()
            .name("proprio-recorder".into())
            .spawn(move || {
                let r = write_loop(sink, &thread_path, &thread_shared, &config);
                // Whatever happened, take no more records: a blocking producer must not wait
                // for a writer that is gone.
                thread_shared.closed.store(true, Ordering::Release);
                r
            })
            .map_err(|source| RecordingError::Spawn { path: path.clone(), source })?;
        Ok(Recorder { handle: RecorderHandle { shared }, writer: Some(writer), path })
    }

    /// A producer handle (clone it for more threads).
    pub fn handle(&self) -> RecorderHandle {
        self.handle.clone()
    }

    /// The file (or sink name) recorded into.
    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn push(&self, record: Record) -> bool {
        self.handle.push(record)
    }

    pub fn state(&self, log_ns: u64, s: &State) -> bool {
        self.handle.state(log_ns, s)
    }

    pub fn command(&self, log_ns: u64, c: &Command) -> bool {
        self.handle.command(log_ns, c)
    }

    pub fn residuals(&self, log_ns: u64, r: &Residuals) -> bool {
        self.handle.residuals(log_ns, r)
    }

    pub fn behavior(&self, log_ns: u64, b: &BehaviorStatus) -> bool {
        self.handle.behavior(log_ns, b)
    }

    pub fn link(&self, log_ns: u64, l: &LinkHealth) -> bool {
        self.handle.link(log_ns, l)
    }

    pub fn detection(&self, log_ns: u64, d: &Detection) -> bool {
        self.handle.detection(log_ns, d)
    }

    pub fn truth(&self, log_ns: u64, e: &TruthEvent) -> bool {
        self.handle.truth(log_ns, e)
    }

    pub fn terrain(&self, log_ns: u64, t: &TerrainEstimate) -> bool {
        self.handle.terrain(log_ns, t)
    }

    /// Messages dropped so far, per channel.
    pub fn dropped(&self) -> TopicCounts {
        self.handle.dropped()
    }

    /// Drains the queue, completes the file and joins the writer thread.
    pub fn finish(mut self) -> Result<RecorderStats, RecordingError> {
        self.stop()
    }

    fn stop(&mut self) -> Result<RecorderStats, RecordingError> {
        self.handle.shared.finishing.store(true, Ordering::Release);
        let Some(writer) = self.writer.take() else {
            return Err(RecordingError::Config {
                path: self.path.clone(),
                message: "already finished".into(),
            });
        };
        let written = writer
            .join()
            .map_err(|_| RecordingError::WriterPanicked { path: self.path.clone() })??;
        Ok(RecorderStats { written, dropped: self.handle.dropped() })
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        if self.writer.is_some() {
            // An error path: still complete the file; the error has nowhere to go.
            let _ = self.stop();
        }
    }
}

fn check(path: &Path, config: &RecorderConfig) -> Result<(), RecordingError> {
    if config.capacity == 0 {
        return Err(RecordingError::Config {
            path: path.to_path_buf(),
            message: "queue capacity must be at least 1".into(),
        });
    }
    Ok(())
}

/// The writer thread's state: the MCAP writer, channel ids, counters, a reused buffer.
struct Sink<W: Write + Seek> {
    out: Writer<W>,
    path: PathBuf,
    channel_ids: [u16; Channel::ALL.len()],
    recorder_id: u16,
    sequence: [u32; Channel::ALL.len()],
    status_sequence: u32,
    written: TopicCounts,
    last_log_ns: u64,
    buf: Vec<u8>,
}

impl<W: Write + Seek> Sink<W> {
    fn open(sink: W, path: &Path) -> Result<Self, RecordingError> {
        let werr = |source| RecordingError::Write { path: path.to_path_buf(), source };
        let options = WriteOptions::new()
            .compression(Some(Compression::Lz4))
            .profile("")
            .library(concat!("proprio-recording/", env!("CARGO_PKG_VERSION")));
        let mut out = Writer::with_options(sink, options).map_err(werr)?;
        let mut add =
            |topic: &str| -> Result<u16, RecordingError> {
                let schema = json::schema(topic).unwrap_or_default();
                let name = schema["title"].as_str().unwrap_or(topic).to_string();
                let data = serde_json::to_vec(&schema).map_err(|source| {
                    RecordingError::Encode { path: path.to_path_buf(), channel: "schema", source }
                })?;
                let schema_id = out.add_schema(&name, "jsonschema", &data).map_err(werr)?;
                out.add_channel(schema_id, topic, "json", &BTreeMap::new()).map_err(werr)
            };
        let mut channel_ids = [0u16; Channel::ALL.len()];
        for c in Channel::ALL {
            channel_ids[c.index()] = add(c.topic())?;
        }
        let recorder_id = add(RECORDER_TOPIC)?;
        Ok(Self {
            out,
            path: path.to_path_buf(),
            channel_ids,
            recorder_id,
            sequence: [0; Channel::ALL.len()],
            status_sequence: 0,
            written: TopicCounts::default(),
            last_log_ns: 0,
            buf: Vec::with_capacity(4096),
        })
    }

    fn write(&mut self, r: &Record) -> Result<(), RecordingError> {
        let channel = r.channel();
        let buf = &mut self.buf;
        let encoded = match r {
            Record::State(_, v) => write_with!(StateDef, buf, v),
            Record::Command(_, v) => write_with!(CommandDef, buf, v),
            Record::Residuals(_, v) => write_with!(ResidualsDef, buf, v),
            Record::Behavior(_, v) => write_with!(BehaviorDef, buf, v),
            Record::Link(_, v) => write_with!(LinkDef, buf, v),
            Record::Detection(_, v) => write_with!(DetectionDef, buf, v),
            Record::Terrain(_, v) => write_with!(TerrainDef, buf, v),
            Record::Truth(_, v) => {
                buf.clear();
                json::write_truth(buf, v)
            }
        };
        encoded.map_err(|source| RecordingError::Encode {
            path: self.path.clone(),
            channel: channel.name(),
            source,
        })?;
        let i = channel.index();
        let header = MessageHeader {
            channel_id: self.channel_ids[i],
            sequence: self.sequence[i],
            log_time: r.log_ns(),
            publish_time: r.publish_ns(),
        };
        self.out
            .write_to_known_channel(&header, &self.buf)
            .map_err(|source| RecordingError::Write { path: self.path.clone(), source })?;
        self.sequence[i] = self.sequence[i].wrapping_add(1);
        *self.written.get_mut(channel) += 1;
        self.last_log_ns = self.last_log_ns.max(r.log_ns());
        Ok(())
    }

    fn status(&mut self, dropped: TopicCounts, last: bool) -> Result<(), RecordingError> {
        let doc = serde_json::json!({
            "final": u8::from(last),
            "written": self.written,
            "dropped": dropped,
        });
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, &doc).map_err(|source| RecordingError::Encode {
            path: self.path.clone(),
            channel: "recorder",
            source,
        })?;
        let header = MessageHeader {
            channel_id: self.recorder_id,
            sequence: self.status_sequence,
            log_time: self.last_log_ns,
            publish_time: self.last_log_ns,
        };
        self.status_sequence = self.status_sequence.wrapping_add(1);
        self.out
            .write_to_known_channel(&header, &self.buf)
            .map_err(|source| RecordingError::Write { path: self.path.clone(), source })
    }

    fn close(
        mut self,
        dropped: TopicCounts,
        config: &RecorderConfig,
    ) -> Result<TopicCounts, RecordingError> {
        self.status(dropped, true)?;
        let mut m = BTreeMap::new();
        for c in Channel::ALL {
            m.insert(format!("written.{}", c.name()), self.written.get(c).to_string());
            m.insert(format!("dropped.{}", c.name()), dropped.get(c).to_string());
        }
        m.insert("complete".into(), (dropped.total() == 0).to_string());
        m.insert("capacity".into(), config.capacity.to_string());
        m.insert("overflow".into(), config.overflow.name().into());
        m.insert("log_time".into(), "board time, ns".into());
        let werr = |source| RecordingError::Write { path: self.path.clone(), source };
        self.out
            .write_metadata(&Metadata { name: RECORDER_METADATA.into(), metadata: m })
            .map_err(werr)?;
        self.out.finish().map_err(werr)?;
        let mut inner = self.out.into_inner();
        inner.flush().map_err(|e| werr(mcap::McapError::Io(e)))?;
        Ok(self.written)
    }
}

fn write_loop<W: Write + Seek>(
    sink: W,
    path: &Path,
    shared: &Shared,
    config: &RecorderConfig,
) -> Result<TopicCounts, RecordingError> {
    let mut sink = Sink::open(sink, path)?;
    let mut last_status = Instant::now();
    loop {
        let mut drained = 0usize;
        while let Some(r) = shared.queue.pop() {
            sink.write(&r)?;
            drained += 1;
            // Keep the status going through a long backlog.
            if drained.is_multiple_of(4096) && last_status.elapsed() >= config.status_period {
                sink.status(TopicCounts::from_atomics(&shared.dropped), false)?;
                last_status = Instant::now();
            }
        }
        if last_status.elapsed() >= config.status_period {
            sink.status(TopicCounts::from_atomics(&shared.dropped), false)?;
            last_status = Instant::now();
        }
        if shared.finishing.load(Ordering::Acquire) {
            if shared.queue.is_empty() {
                break;
            }
        } else if drained == 0 {
            std::thread::sleep(config.poll_interval);
        }
    }
    // Take no more, then write what slipped in before the door closed.
    shared.closed.store(true, Ordering::Release);
    while let Some(r) = shared.queue.pop() {
        sink.write(&r)?;
    }
    sink.close(TopicCounts::from_atomics(&shared.dropped), config)
}
