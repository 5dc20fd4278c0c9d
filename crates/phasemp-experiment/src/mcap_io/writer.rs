//! A chunked, indexed MCAP writer for files written whole.
//!
//! The mcap crate's writer streams every field of every record through its
//! zstd encoder, about seven calls a message; for a trajectory of 6000
//! messages that cost more than the compression itself. Here a chunk's
//! records are encoded into one buffer and compressed in one call, which
//! cuts the time to write a trajectory by a third (docs/method.md §5).
//! Reading stays with the mcap crate, and the tests read these files with
//! it.
//!
//! The layout is the one the MCAP specification recommends for indexed
//! files: header; schemas and channels; chunks closed once they hold
//! [`CHUNK_SIZE`] uncompressed bytes, each followed by its message indexes; data end with
//! the data section's CRC; a summary with the schemas, channels, statistics
//! and chunk indexes, its summary offsets, and the footer.

use mcap::records::op;
use std::collections::BTreeMap;
use std::io::Write;

/// Uncompressed bytes after which a chunk is closed (the mcap crate's default).
pub(super) const CHUNK_SIZE: usize = 1 << 20;

/// zstd level of the chunks: the fastest positive level (the files are
/// mostly float samples, which compress to ~41 % at any level).
const ZSTD_LEVEL: i32 = 1;

/// What the summary's chunk index says of one chunk.
struct ChunkIndex {
    start_time: u64,
    end_time: u64,
    offset: u64,
    length: u64,
    /// Channel id -> offset of its message index record.
    message_index_offsets: BTreeMap<u16, u64>,
    message_index_length: u64,
    compressed_size: u64,
    uncompressed_size: u64,
}

/// An MCAP file being written to `out`: schemas and channels first, then
/// messages in the order they are logged.
pub(super) struct Writer<W: Write> {
    out: Counting<W>,
    /// The summary's schema and channel records, as written in the data section.
    schemas: Vec<u8>,
    channels: Vec<u8>,
    schema_count: u16,
    channel_count: u32,
    /// The open chunk's records, uncompressed, and its messages' times.
    chunk: Vec<u8>,
    chunk_times: Option<(u64, u64)>,
    /// The open chunk's message index: channel id -> (log time, offset).
    index: BTreeMap<u16, Vec<(u64, u64)>>,
    chunk_indexes: Vec<ChunkIndex>,
    message_counts: BTreeMap<u16, u64>,
    times: Option<(u64, u64)>,
}

impl<W: Write> Writer<W> {
    /// Starts the file with its magic and header (`profile`, and this
    /// library as the writer).
    pub(super) fn new(out: W, profile: &str) -> std::io::Result<Self> {
        let mut out = Counting::new(out);
        out.write_all(mcap::MAGIC)?;
        let mut header = Vec::new();
        put_str(&mut header, profile);
        put_str(&mut header, concat!("phasemp ", env!("CARGO_PKG_VERSION")));
        out.write_all(&record(op::HEADER, &header))?;
        Ok(Self {
            out,
            schemas: Vec::new(),
            channels: Vec::new(),
            schema_count: 0,
            channel_count: 0,
            chunk: Vec::with_capacity(CHUNK_SIZE + (64 << 10)),
            chunk_times: None,
            index: BTreeMap::new(),
            chunk_indexes: Vec::new(),
            message_counts: BTreeMap::new(),
            times: None,
        })
    }

    /// Adds a schema; returns its id (1, 2, ...).
    pub(super) fn add_schema(&mut self, name: &str, encoding: &str, data: &[u8]) -> std::io::Result<u16> {
        self.schema_count += 1;
        let id = self.schema_count;
        let mut body = id.to_le_bytes().to_vec();
        put_str(&mut body, name);
        put_str(&mut body, encoding);
        put_bytes(&mut body, data);
        let record = record(op::SCHEMA, &body);
        self.out.write_all(&record)?;
        self.schemas.extend_from_slice(&record);
        Ok(id)
    }

    /// Adds a channel on `topic` with `schema`'s messages, no metadata;
    /// returns its id (0, 1, ...).
    pub(super) fn add_channel(&mut self, schema: u16, topic: &str, encoding: &str) -> std::io::Result<u16> {
        let id = u16::try_from(self.channel_count).map_err(|_| std::io::Error::other("too many channels"))?;
        self.channel_count += 1;
        let mut body = id.to_le_bytes().to_vec();
        body.extend_from_slice(&schema.to_le_bytes());
        put_str(&mut body, topic);
        put_str(&mut body, encoding);
        body.extend_from_slice(&0u32.to_le_bytes()); // metadata: empty map
        let record = record(op::CHANNEL, &body);
        self.out.write_all(&record)?;
        self.channels.extend_from_slice(&record);
        self.message_counts.insert(id, 0);
        Ok(id)
    }

    /// Adds a message on `channel`, logged and published at `time` ns.
    pub(super) fn write(
        &mut self,
        channel: u16,
        sequence: u32,
        time: u64,
        data: &[u8],
    ) -> std::io::Result<()> {
        let offset = self.chunk.len() as u64;
        self.chunk.push(op::MESSAGE);
        self.chunk.extend_from_slice(&(22 + data.len() as u64).to_le_bytes());
        self.chunk.extend_from_slice(&channel.to_le_bytes());
        self.chunk.extend_from_slice(&sequence.to_le_bytes());
        self.chunk.extend_from_slice(&time.to_le_bytes());
        self.chunk.extend_from_slice(&time.to_le_bytes());
        self.chunk.extend_from_slice(data);
        self.index.entry(channel).or_default().push((time, offset));
        *self.message_counts.get_mut(&channel).ok_or_else(|| std::io::Error::other("unknown channel"))? += 1;
        self.chunk_times = Some(widen(self.chunk_times, time));
        self.times = Some(widen(self.times, time));
        if self.chunk.len() >= CHUNK_SIZE {
            self.close_chunk()?;
        }
        Ok(())
    }

    /// Writes the open chunk, compressed, and its message indexes.
    fn close_chunk(&mut self) -> std::io::Result<()> {
        let Some((start_time, end_time)) = self.chunk_times.take() else { return Ok(()) };
        let offset = self.out.position;
        let compressed = zstd::bulk::compress(&self.chunk, ZSTD_LEVEL)?;
        let mut header = Vec::with_capacity(64);
        header.extend_from_slice(&start_time.to_le_bytes());
        header.extend_from_slice(&end_time.to_le_bytes());
        header.extend_from_slice(&(self.chunk.len() as u64).to_le_bytes());
        header.extend_from_slice(&crc32fast::hash(&self.chunk).to_le_bytes());
        put_str(&mut header, "zstd");
        header.extend_from_slice(&(compressed.len() as u64).to_le_bytes());
        let length = (header.len() + compressed.len()) as u64;
        self.out.write_all(&[op::CHUNK])?;
        self.out.write_all(&length.to_le_bytes())?;
        self.out.write_all(&header)?;
        self.out.write_all(&compressed)?;
        let message_index_start = self.out.position;
        let mut message_index_offsets = BTreeMap::new();
        for (&channel, entries) in &self.index {
            message_index_offsets.insert(channel, self.out.position);
            let mut body = Vec::with_capacity(6 + 16 * entries.len());
            body.extend_from_slice(&channel.to_le_bytes());
            body.extend_from_slice(&(16 * entries.len() as u32).to_le_bytes());
            for (time, offset) in entries {
                body.extend_from_slice(&time.to_le_bytes());
                body.extend_from_slice(&offset.to_le_bytes());
            }
            self.out.write_all(&record(op::MESSAGE_INDEX, &body))?;
        }
        self.chunk_indexes.push(ChunkIndex {
            start_time,
            end_time,
            offset,
            length: 9 + length,
            message_index_offsets,
            message_index_length: self.out.position - message_index_start,
            compressed_size: compressed.len() as u64,
            uncompressed_size: self.chunk.len() as u64,
        });
        self.chunk.clear();
        self.index.clear();
        Ok(())
    }

    /// Closes the last chunk and writes the data end, the summary and the
    /// footer; returns the output.
    pub(super) fn finish(mut self) -> std::io::Result<W> {
        self.close_chunk()?;
        let data_crc = self.out.crc.clone().finalize();
        self.out.write_all(&record(op::DATA_END, &data_crc.to_le_bytes()))?;
        let summary_start = self.out.position;
        self.out.crc = crc32fast::Hasher::new();
        let mut groups = Vec::new();
        let schemas = std::mem::take(&mut self.schemas);
        let channels = std::mem::take(&mut self.channels);
        let statistics = record(op::STATISTICS, &self.statistics());
        let chunk_indexes: Vec<u8> = self.chunk_indexes.iter().flat_map(chunk_index_record).collect();
        for (opcode, bytes) in [
            (op::SCHEMA, &schemas),
            (op::CHANNEL, &channels),
            (op::STATISTICS, &statistics),
            (op::CHUNK_INDEX, &chunk_indexes),
        ] {
            if !bytes.is_empty() {
                groups.push((opcode, self.out.position, bytes.len() as u64));
                self.out.write_all(bytes)?;
            }
        }
        let summary_offset_start = self.out.position;
        for (opcode, start, length) in groups {
            let mut body = vec![opcode];
            body.extend_from_slice(&start.to_le_bytes());
            body.extend_from_slice(&length.to_le_bytes());
            self.out.write_all(&record(op::SUMMARY_OFFSET, &body))?;
        }
        // The footer's CRC covers the summary up to and including its own
        // two offsets.
        let mut footer = summary_start.to_le_bytes().to_vec();
        footer.extend_from_slice(&summary_offset_start.to_le_bytes());
        let mut footer_record = vec![op::FOOTER];
        footer_record.extend_from_slice(&(footer.len() as u64 + 4).to_le_bytes());
        footer_record.extend_from_slice(&footer);
        self.out.write_all(&footer_record)?;
        let summary_crc = self.out.crc.clone().finalize();
        self.out.write_all(&summary_crc.to_le_bytes())?;
        self.out.write_all(mcap::MAGIC)?;
        Ok(self.out.inner)
    }

    fn statistics(&self) -> Vec<u8> {
        let (start, end) = self.times.unwrap_or((0, 0));
        let mut body = Vec::new();
        body.extend_from_slice(&self.message_counts.values().sum::<u64>().to_le_bytes());
        body.extend_from_slice(&self.schema_count.to_le_bytes());
        body.extend_from_slice(&self.channel_count.to_le_bytes());
        body.extend_from_slice(&0u32.to_le_bytes()); // attachments
        body.extend_from_slice(&0u32.to_le_bytes()); // metadata
        body.extend_from_slice(&(self.chunk_indexes.len() as u32).to_le_bytes());
        body.extend_from_slice(&start.to_le_bytes());
        body.extend_from_slice(&end.to_le_bytes());
        put_map(&mut body, &self.message_counts);
        body
    }
}

fn chunk_index_record(c: &ChunkIndex) -> Vec<u8> {
    let mut body = Vec::new();
    for v in [c.start_time, c.end_time, c.offset, c.length] {
        body.extend_from_slice(&v.to_le_bytes());
    }
    put_map(&mut body, &c.message_index_offsets);
    body.extend_from_slice(&c.message_index_length.to_le_bytes());
    put_str(&mut body, "zstd");
    body.extend_from_slice(&c.compressed_size.to_le_bytes());
    body.extend_from_slice(&c.uncompressed_size.to_le_bytes());
    record(op::CHUNK_INDEX, &body)
}

fn widen(bounds: Option<(u64, u64)>, t: u64) -> (u64, u64) {
    bounds.map_or((t, t), |(a, b)| (a.min(t), b.max(t)))
}

/// A record: opcode, body length, body.
fn record(opcode: u8, body: &[u8]) -> Vec<u8> {
    let mut r = Vec::with_capacity(9 + body.len());
    r.push(opcode);
    r.extend_from_slice(&(body.len() as u64).to_le_bytes());
    r.extend_from_slice(body);
    r
}

fn put_str(buf: &mut Vec<u8>, s: &str) {
    put_bytes(buf, s.as_bytes());
}

fn put_bytes(buf: &mut Vec<u8>, b: &[u8]) {
    buf.extend_from_slice(&(b.len() as u32).to_le_bytes());
    buf.extend_from_slice(b);
}

/// A `u16 -> u64` map: its entries' byte length, then the entries.
fn put_map(buf: &mut Vec<u8>, map: &BTreeMap<u16, u64>) {
    buf.extend_from_slice(&(10 * map.len() as u32).to_le_bytes());
    for (k, v) in map {
        buf.extend_from_slice(&k.to_le_bytes());
        buf.extend_from_slice(&v.to_le_bytes());
    }
}

/// A writer that counts its bytes and their CRC.
struct Counting<W> {
    inner: W,
    position: u64,
    crc: crc32fast::Hasher,
}

impl<W: Write> Counting<W> {
    fn new(inner: W) -> Self {
        Self { inner, position: 0, crc: crc32fast::Hasher::new() }
    }

    fn write_all(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        self.inner.write_all(bytes)?;
        self.crc.update(bytes);
        self.position += bytes.len() as u64;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A message as written: channel, time, data.
    type Sent = (u16, u64, Vec<u8>);

    /// Messages on two channels, of 0 to 699 bytes that compress poorly, enough
    /// for several chunks; returns the file and every message.
    fn file(messages: usize) -> (Vec<u8>, Vec<Sent>) {
        let mut w = Writer::new(Vec::new(), "ros2").unwrap();
        let schema = w.add_schema("test_msgs/msg/Blob", "ros2msg", b"uint8[] data").unwrap();
        let a = w.add_channel(schema, "/a", "cdr").unwrap();
        let b = w.add_channel(schema, "/b", "cdr").unwrap();
        let mut sent = Vec::new();
        for i in 0..messages {
            let channel = if i % 3 == 0 { b } else { a };
            let data: Vec<u8> = (0..i % 700).map(|k| ((k * 7919 + i * 104_729) >> 3) as u8).collect();
            let time = 1_000_000 * i as u64 + 7;
            w.write(channel, i as u32, time, &data).unwrap();
            sent.push((channel, time, data));
        }
        (w.finish().unwrap(), sent)
    }

    #[test]
    fn a_linear_read_gives_every_message_in_order() {
        let (bytes, sent) = file(6000);
        let read: Vec<_> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                assert_eq!(m.log_time, m.publish_time);
                assert_eq!(m.channel.schema.as_ref().unwrap().name, "test_msgs/msg/Blob");
                let topic = if m.channel.id == 0 { "/a" } else { "/b" };
                assert_eq!(m.channel.topic, topic);
                (m.channel.id, m.log_time, m.data.into_owned())
            })
            .collect();
        assert_eq!(read, sent);
    }

    #[test]
    fn the_summary_indexes_every_message() {
        let (bytes, sent) = file(6000);
        let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
        let stats = summary.stats.as_ref().unwrap();
        assert_eq!(stats.message_count, sent.len() as u64);
        assert_eq!(stats.channel_message_counts[&0], sent.iter().filter(|m| m.0 == 0).count() as u64);
        assert_eq!(stats.channel_message_counts[&1], sent.iter().filter(|m| m.0 == 1).count() as u64);
        assert_eq!((stats.schema_count, stats.channel_count), (1, 2));
        assert_eq!((stats.message_start_time, stats.message_end_time), (sent[0].1, sent[sent.len() - 1].1));
        assert!(summary.chunk_indexes.len() >= 2, "{} chunks", summary.chunk_indexes.len());
        assert_eq!(stats.chunk_count as usize, summary.chunk_indexes.len());
        // Chunks and their message indexes tile the data section up to its end.
        let data_end = mcap::read::footer(&bytes).unwrap().summary_start - 13;
        let ends = summary
            .chunk_indexes
            .iter()
            .map(|c| c.chunk_start_offset + c.chunk_length + c.message_index_length);
        let starts = summary.chunk_indexes.iter().skip(1).map(|c| c.chunk_start_offset).chain([data_end]);
        assert!(ends.eq(starts));
        let mut indexed = Vec::new();
        let last = summary.chunk_indexes.len() - 1;
        for (c, chunk) in summary.chunk_indexes.iter().enumerate() {
            // Chunks of about 1 MiB (docs/method.md §5): closed by the
            // message that fills one, which is at most 730 bytes here.
            assert!(chunk.uncompressed_size <= (1 << 20) + 1000);
            assert!(
                c == last || chunk.uncompressed_size >= 1 << 20,
                "chunk {c}: {}",
                chunk.uncompressed_size
            );
            for (channel, entries) in summary.read_message_indexes(&bytes, chunk).unwrap() {
                for (k, entry) in entries.iter().enumerate() {
                    assert!(
                        chunk.message_start_time <= entry.log_time
                            && entry.log_time <= chunk.message_end_time
                    );
                    indexed.push((channel.id, entry.log_time));
                    // Decompressing the chunk for every message would take
                    // seconds unoptimized: every 37th message, and the last.
                    if k % 37 == 0 || k + 1 == entries.len() {
                        let m = summary.seek_message(&bytes, chunk, entry).unwrap();
                        let i = (m.log_time / 1_000_000) as usize;
                        assert_eq!((m.channel.id, m.log_time, &*m.data), (sent[i].0, sent[i].1, &*sent[i].2));
                    }
                }
            }
        }
        indexed.sort_by_key(|m| m.1);
        assert!(indexed.iter().eq(sent.iter().map(|m| (m.0, m.1)).collect::<Vec<_>>().iter()));
    }

    #[test]
    fn the_crcs_cover_the_data_and_the_summary() {
        let (bytes, _) = file(3000);
        let footer = mcap::read::footer(&bytes).unwrap();
        let summary_start = footer.summary_start as usize;
        // Data end: opcode, length 4, the CRC of every byte before it.
        let data_end = summary_start - 13;
        assert_eq!(bytes[data_end], op::DATA_END);
        let crc = u32::from_le_bytes(bytes[data_end + 9..summary_start].try_into().unwrap());
        assert_eq!(crc, crc32fast::hash(&bytes[..data_end]));
        let crc_at = bytes.len() - mcap::MAGIC.len() - 4;
        assert_eq!(footer.summary_crc, crc32fast::hash(&bytes[summary_start..crc_at]));
        // Every chunk's CRC is checked as it is read.
        let options = mcap::sans_io::LinearReaderOptions::default().with_validate_chunk_crcs(true);
        let mut reader = mcap::sans_io::LinearReader::new_with_options(options);
        let mut rest = bytes.as_slice();
        let mut messages = 0;
        while let Some(event) = reader.next_event() {
            match event.unwrap() {
                mcap::sans_io::LinearReadEvent::ReadRequest(need) => {
                    let n = need.min(rest.len());
                    reader.insert(n).copy_from_slice(&rest[..n]);
                    reader.notify_read(n);
                    rest = &rest[n..];
                }
                mcap::sans_io::LinearReadEvent::Record { opcode, .. } => {
                    messages += usize::from(opcode == op::MESSAGE)
                }
            }
        }
        assert_eq!(messages, 3000);
    }

    #[test]
    fn a_file_without_messages_has_an_empty_summary() {
        let (bytes, _) = file(0);
        let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
        assert!(summary.chunk_indexes.is_empty());
        assert_eq!(summary.stats.unwrap().message_count, 0);
        assert_eq!(summary.channels.len(), 2);
        assert_eq!(mcap::MessageStream::new(&bytes).unwrap().count(), 0);
    }
}
