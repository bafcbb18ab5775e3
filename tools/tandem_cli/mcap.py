"""Reading an MCAP file (https://mcap.dev/spec), as tandem-recorder writes it
(common/record/src/mcap.cpp): every record of the data section in order, chunks decompressed
(zstd through python3-zstandard, lz4 through python3-lz4, or none), and whether the file is
whole (its summary, footer and closing magic). Only what `tandem record` needs: schemas,
channels, messages, metadata and statistics, each chunk's CRC checked; attachments are
skipped."""

import struct
import zlib

from .errors import TandemError

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_STATISTICS, OP_METADATA, OP_DATA_END = 0x0B, 0x0C, 0x0F


class McapError(TandemError):
    pass


class _Cursor:
    def __init__(self, data, where):
        self.data, self.at, self.where = data, 0, where

    def take(self, n):
        if self.at + n > len(self.data):
            raise McapError(f"{self.where}: truncated at byte {self.at} (wanted {n} more)")
        out = self.data[self.at:self.at + n]
        self.at += n
        return out

    def u8(self):
        return self.take(1)[0]

    def u16(self):
        return struct.unpack("<H", self.take(2))[0]

    def u32(self):
        return struct.unpack("<I", self.take(4))[0]

    def u64(self):
        return struct.unpack("<Q", self.take(8))[0]

    def string(self):
        return self.take(self.u32()).decode("utf-8")

    def string_map(self):
        end = self.u32()
        inner = _Cursor(self.take(end), self.where)
        out = {}
        while inner.at < len(inner.data):
            key = inner.string()
            out[key] = inner.string()
        return out


def _decompress(compression, data, size, where):
    if compression == "":
        return data
    if compression == "zstd":
        try:
            import zstandard
        except ImportError:
            raise McapError(f"{where}: zstd chunk, but python3-zstandard is not installed "
                            f"(apt install python3-zstandard)") from None
        try:
            return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        except zstandard.ZstdError as error:
            raise McapError(f"{where}: zstd chunk does not decompress: {error}") from None
    if compression == "lz4":
        try:
            import lz4.frame
        except ImportError:
            raise McapError(f"{where}: lz4 chunk, but python3-lz4 is not installed") from None
        try:
            return lz4.frame.decompress(data)
        except RuntimeError as error:
            raise McapError(f"{where}: lz4 chunk does not decompress: {error}") from None
    raise McapError(f"{where}: chunk compression {compression!r}; expected zstd, lz4 or none")


class McapFile:
    """An MCAP file read whole: .schemas {id: (name, encoding, data)}, .channels {id: (topic,
    schema id, message encoding, metadata)}, .messages [(channel id, sequence, log_time,
    publish_time, data)] in file order, .metadata {name: {key: value}}, .statistics (dict or
    None), .complete (summary, footer and closing magic present)."""

    def __init__(self, path):
        self.path = path
        with open(path, "rb") as f:
            data = f.read()
        if not data.startswith(MAGIC):
            raise McapError(f"{path}: not an MCAP file (no magic {MAGIC!r} at the start)")
        self.schemas, self.channels, self.messages, self.metadata = {}, {}, [], {}
        self.statistics, self.library, self.data_end = None, None, False
        self.complete = len(data) >= 2 * len(MAGIC) and data.endswith(MAGIC)
        at = len(MAGIC)
        end = len(data) - (len(MAGIC) if self.complete else 0)
        while at + 9 <= end:
            op, length = struct.unpack_from("<BQ", data, at)
            body = data[at + 9:at + 9 + length]
            if len(body) < length:
                # A file whose writer was killed: what is whole so far counts.
                self.complete = False
                break
            self._record(op, body, f"{path}: record at byte {at}")
            at += 9 + length
            if op == OP_FOOTER:
                break

    def _record(self, op, body, where, in_chunk=False):
        c = _Cursor(body, where)
        if op == OP_HEADER:
            c.string()
            self.library = c.string()
        elif op == OP_SCHEMA:
            sid, name, encoding = c.u16(), c.string(), c.string()
            self.schemas[sid] = (name, encoding, c.take(c.u32()))
        elif op == OP_CHANNEL:
            cid, sid, topic, encoding = c.u16(), c.u16(), c.string(), c.string()
            self.channels[cid] = (topic, sid, encoding, c.string_map())
        elif op == OP_MESSAGE:
            cid, seq, log_time, publish_time = c.u16(), c.u32(), c.u64(), c.u64()
            self.messages.append((cid, seq, log_time, publish_time, body[c.at:]))
        elif op == OP_CHUNK and not in_chunk:
            c.u64(), c.u64()
            size, crc, compression = c.u64(), c.u32(), c.string()
            records = _decompress(compression, c.take(c.u64()), size, where)
            if len(records) != size:
                raise McapError(f"{where}: chunk of {len(records)} bytes, its header says {size}")
            if crc and zlib.crc32(records) != crc:
                raise McapError(f"{where}: chunk CRC {zlib.crc32(records):08x}, its header says {crc:08x}")
            at = 0
            while at + 9 <= len(records):
                inner_op, length = struct.unpack_from("<BQ", records, at)
                self._record(inner_op, records[at + 9:at + 9 + length], f"{where}, offset {at} in the chunk",
                             in_chunk=True)
                at += 9 + length
        elif op == OP_METADATA:
            name = c.string()
            self.metadata[name] = c.string_map()
        elif op == OP_STATISTICS:
            stats = {"message_count": c.u64(), "schema_count": c.u16(), "channel_count": c.u32(),
                     "attachment_count": c.u32(), "metadata_count": c.u32(), "chunk_count": c.u32(),
                     "message_start_time": c.u64(), "message_end_time": c.u64()}
            counts = _Cursor(c.take(c.u32()), where)
            stats["channel_message_counts"] = {}
            while counts.at < len(counts.data):
                cid = counts.u16()
                stats["channel_message_counts"][cid] = counts.u64()
            self.statistics = stats
        elif op == OP_DATA_END:
            self.data_end = True
        # Message indexes, chunk indexes, summary offsets, attachments: not needed to read.
