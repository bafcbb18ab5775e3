"""Reading a Tandem recording: MCAP (tools/tandem_cli/mcap.py) or rosbag2's SQLite layout
(tables topics, messages, metadata), holding CDR samples (docs/recording.md), decoded with the IDL the recording carries (or the
repository's idl/ when it carries none) through tools/idlgen/idlparse.py -- the same parser
that generates the C++ structs, so there is one description of every message.

Samples are decoded into flat rows: one value per primitive, named by its path
(`header.step`, `position_m[2]`). `tandem record`, `tools/plot --recording` and the tests
use this module."""

import csv
import json
import os
import sqlite3
import struct
import subprocess
import sys
import tempfile

from . import mcap
from .errors import TandemError, UsageError
from .paths import REPO_DIR, TOOLS_DIR, program

sys.path.insert(0, os.path.join(TOOLS_DIR, "idlgen"))
import idlparse  # noqa: E402  (tools/idlgen, path above)

# idl type -> struct format character (little or big endian chosen per sample)
_FORMATS = {"double": "d", "float": "f", "boolean": "?", "octet": "B", "char": "c",
            "int8": "b", "uint8": "B", "int16": "h", "uint16": "H", "int32": "i",
            "uint32": "I", "int64": "q", "uint64": "Q", "long": "i"}
# Encapsulation identifiers of plain CDR (XCDR1), as RTPS carries them.
_ENCAPSULATION = {b"\x00\x00": ">", b"\x00\x01": "<"}


class RecordingError(TandemError):
    """A file that is not a readable recording, or a sample that does not decode."""


class Layout:
    """How one type decodes: flat column names, and a fast path for fixed-size types."""

    def __init__(self, struct_def, structs):
        self.type = struct_def.scoped
        self._structs = structs
        self._def = struct_def
        self.names = []
        self._collect(struct_def, "")
        # Fixed-size types (no strings) have static alignment: one unpack call per sample.
        fmt, offset = self._fixed_format(struct_def, 0)
        self._fixed = {e: struct.Struct(e + fmt) for e in "<>"} if fmt is not None else None

    def _collect(self, s, prefix):
        for f in s.fields:
            for name in _element_names(prefix + f.name, f.array):
                if f.is_primitive:
                    self.names.append(name)
                else:
                    self._collect(idlparse.struct_by_name(self._structs, f.idl_type), name + ".")

    def _fixed_format(self, s, offset):
        fmt = ""
        for f in s.fields:
            for _ in range(f.array or 1):
                if f.is_string:
                    return None, offset
                if f.is_primitive:
                    size = struct.calcsize("<" + _FORMATS[f.idl_type])
                    pad = (-offset) % min(size, 8)
                    fmt += "x" * pad + _FORMATS[f.idl_type]
                    offset += pad + size
                else:
                    sub, offset = self._fixed_format(
                        idlparse.struct_by_name(self._structs, f.idl_type), offset)
                    if sub is None:
                        return None, offset
                    fmt += sub
        return fmt, offset

    def decode(self, data, where=""):
        """The flat row of one serialized sample (with its encapsulation header)."""
        endian = _ENCAPSULATION.get(bytes(data[:2]))
        if endian is None:
            raise RecordingError(f"{where}: encapsulation {bytes(data[:4]).hex()} is not plain "
                                 f"CDR (expected 00000000 or 00010000)")
        body = memoryview(data)[4:]
        try:
            if self._fixed is not None:
                return list(self._fixed[endian].unpack_from(body))
            out = []
            self._decode_slow(self._def, body, 0, endian, out)
            return out
        except (struct.error, UnicodeDecodeError, IndexError) as error:
            raise RecordingError(f"{where}: {self.type} does not decode ({len(data)} bytes): "
                                 f"{error}") from None

    def _decode_slow(self, s, body, offset, endian, out):
        for f in s.fields:
            for _ in range(f.array or 1):
                if f.is_string:
                    offset += (-offset) % 4
                    (length,) = struct.unpack_from(endian + "I", body, offset)
                    offset += 4
                    if length == 0 or offset + length > len(body):
                        raise struct.error(f"string {f.name}: bad length {length}")
                    out.append(bytes(body[offset:offset + length - 1]).decode("utf-8"))
                    offset += length
                elif f.is_primitive:
                    code = _FORMATS[f.idl_type]
                    size = struct.calcsize("<" + code)
                    offset += (-offset) % min(size, 8)
                    out.append(struct.unpack_from(endian + code, body, offset)[0])
                    offset += size
                else:
                    offset = self._decode_slow(idlparse.struct_by_name(self._structs, f.idl_type),
                                               body, offset, endian, out)
        return offset


def _element_names(name, array):
    return [name] if not array else [f"{name}[{i}]" for i in range(array)]


class Topic:
    def __init__(self, topic_id, name, type_name, fmt, qos):
        self.id, self.name, self.type, self.serialization_format, self.qos = (
            topic_id, name, type_name, fmt, qos)


class Recording:
    """An open recording (read-only)."""

    def __init__(self, path):
        self.path = path
        if not os.path.isfile(path):
            raise UsageError(f"recording {path!r}: no such file")
        with open(path, "rb") as f:
            is_mcap = f.read(len(mcap.MAGIC)) == mcap.MAGIC
        self._mcap = None
        if is_mcap:
            self._open_mcap(path)
        else:
            self._open_sqlite(path)
        self.tandem = self.metadata.get("tandem", {})
        self._structs = self._load_idl()
        self._layouts = {}

    def _open_mcap(self, path):
        try:
            self._mcap = mcap.McapFile(path)
        except mcap.McapError as error:
            raise RecordingError(f"recording {path!r}: {error}") from None
        except OSError as error:
            raise RecordingError(f"recording {path!r}: {error.strerror}") from None
        self.format = "mcap"
        self.metadata = {}
        for name, entries in self._mcap.metadata.items():
            # The recorder writes strings as they are and everything else as JSON text.
            decoded = {}
            for key, value in entries.items():
                try:
                    decoded[key] = json.loads(value)
                except ValueError:
                    decoded[key] = value
            self.metadata[name] = decoded
        self.topics = []
        for cid, (topic, sid, encoding, meta) in sorted(self._mcap.channels.items()):
            schema = self._mcap.schemas.get(sid)
            if schema is None:
                raise RecordingError(f"recording {path!r}: channel {cid} ({topic}) names schema "
                                     f"{sid}, which the file does not hold")
            self.topics.append(Topic(cid, topic, schema[0], encoding,
                                     meta.get("offered_qos_profiles", "")))

    def _open_sqlite(self, path):
        self.format = "db3"
        try:
            self._db = sqlite3.connect(f"file:{os.path.abspath(path)}?mode=ro", uri=True)
            tables = {row[0] for row in self._db.execute(
                "SELECT name FROM sqlite_master WHERE type='table'")}
        except sqlite3.DatabaseError as error:
            raise RecordingError(f"recording {path!r}: neither MCAP nor an SQLite file "
                                 f"({error})") from None
        missing = {"topics", "messages"} - tables
        if missing:
            raise RecordingError(f"recording {path!r}: no table {', '.join(sorted(missing))}; "
                                 f"expected rosbag2's layout (topics, messages)")
        self.metadata = {}
        if "metadata" in tables:
            row = self._db.execute("SELECT metadata FROM metadata ORDER BY id DESC LIMIT 1"
                                   ).fetchone()
            if row:
                try:
                    self.metadata = json.loads(row[0])
                except ValueError:
                    self.metadata = {}
        columns = {row[1] for row in self._db.execute("PRAGMA table_info(messages)")}
        self._source_column = "source_timestamp" if "source_timestamp" in columns else "0"
        self.topics = [Topic(*row) for row in self._db.execute(
            "SELECT id, name, type, serialization_format, offered_qos_profiles FROM topics "
            "ORDER BY id")]

    @property
    def complete(self):
        """False when the recorder did not close the file (no metadata written; for MCAP also
        no summary, footer and closing magic)."""
        if self._mcap is not None:
            return self._mcap.complete and "tandem" in self.metadata
        return bool(self.metadata)

    def _load_idl(self):
        files = self.tandem.get("idl")
        try:
            if files:
                with tempfile.TemporaryDirectory() as tmp:
                    for name, text in files.items():
                        with open(os.path.join(tmp, os.path.basename(name)), "w",
                                  encoding="utf-8") as out:
                            out.write(text)
                    return idlparse.parse_files(sorted(os.path.join(tmp, n) for n in files))
            idl_dir = os.path.join(REPO_DIR, "idl", "tandem")
            return idlparse.parse_files(sorted(os.path.join(idl_dir, n)
                                               for n in os.listdir(idl_dir) if n.endswith(".idl")))
        except idlparse.IdlError as error:
            raise RecordingError(f"recording {self.path!r}: its IDL does not parse: "
                                 f"{error}") from None

    def topic(self, name):
        for t in self.topics:
            if t.name == name:
                return t
        return None

    def layout(self, topic):
        if topic.type not in self._layouts:
            if topic.serialization_format != "cdr":
                raise RecordingError(f"topic {topic.name}: serialization format "
                                     f"{topic.serialization_format!r}; expected 'cdr'")
            try:
                struct_def = idlparse.struct_by_name(self._structs, topic.type)
            except KeyError:
                raise RecordingError(f"topic {topic.name}: type {topic.type!r} is not in the "
                                     f"recording's IDL") from None
            self._layouts[topic.type] = Layout(struct_def, self._structs)
        return self._layouts[topic.type]

    def stats(self):
        """{topic id: (count, first receive ns, last receive ns)}"""
        if self._mcap is not None:
            out = {}
            for cid, _seq, log_time, _pub, _data in self._mcap.messages:
                n, first, last = out.get(cid, (0, log_time, log_time))
                out[cid] = (n + 1, min(first, log_time), max(last, log_time))
            return out
        return {row[0]: row[1:] for row in self._db.execute(
            "SELECT topic_id, COUNT(*), MIN(timestamp), MAX(timestamp) FROM messages "
            "GROUP BY topic_id")}

    def stream(self, name):
        """The recorded topics of `name`: the topic itself, or, when none has that name, the
        topics under it of one type (tandem/allocation: its per-UAV slices
        tandem/allocation/uav<i>). Empty when there is neither."""
        topic = self.topic(name)
        if topic is not None:
            return [topic]
        under = [t for t in self.topics if t.name.startswith(name + "/")]
        types = {t.type for t in under}
        if len(types) > 1:
            raise RecordingError(f"topic {name}: the topics under it have several types "
                                 f"({', '.join(sorted(types))}); name one of them")
        return under

    def samples(self, name):
        """(receive_ns, source_ns, flat row) of every sample of topic `name` (or of the topics
        under it, see stream()), in receive order."""
        topics = self.stream(name)
        if not topics:
            return
        layout = self.layout(topics[0])
        if self._mcap is not None:
            ids = {t.id for t in topics}
            chosen = [(log_time, i, pub, data) for i, (cid, _seq, log_time, pub, data)
                      in enumerate(self._mcap.messages) if cid in ids]
            chosen.sort(key=lambda m: (m[0], m[1]))
            for receive_ns, index, source_ns, data in chosen:
                yield receive_ns, source_ns, layout.decode(data, f"{name} message {index + 1}")
            return
        marks = ", ".join("?" * len(topics))
        query = (f"SELECT id, timestamp, {self._source_column}, data FROM messages "
                 f"WHERE topic_id IN ({marks}) ORDER BY timestamp, id")
        for message_id, receive_ns, source_ns, data in self._db.execute(
                query, tuple(t.id for t in topics)):
            yield receive_ns, source_ns, layout.decode(data, f"{name} message {message_id}")

    def table(self, name):
        """(column names, rows) of a topic (or of the topics under it, see stream()):
        receive_ns, source_ns, then the decoded fields."""
        topics = self.stream(name)
        if not topics:
            return [], []
        names = ["receive_ns", "source_ns"] + self.layout(topics[0]).names
        return names, [[r, s, *row] for r, s, row in self.samples(name)]

    def by_step(self, name, key=None):
        """{step: row} (or {(step, key value): row}) with the first sample received of each."""
        names, rows = self.table(name)
        if not names:
            return names, {}
        step = names.index("header.step")
        key_index = names.index(key) if key else None
        out = {}
        for row in rows:
            k = row[step] if key is None else (row[step], row[key_index])
            out.setdefault(k, row)
        return names, out


def derive(rec, out_dir):
    """The flight record of the recording -- out_dir/trajectory.csv and the flight figures of
    out_dir/summary.json -- by the plant's own code (tandem-record-derive: chain::FlightLog fed
    the recorded samples as the plant fed it, with the parameters and scenario the run flew).
    Returns the summary."""
    derive_program = program("tandem-record-derive")
    if derive_program is None:
        raise RecordingError("tandem-record-derive not found (build the project: cmake --build build; "
                             "or set TANDEM_BIN_DIR)")
    res = subprocess.run([derive_program, rec.path, "--out", out_dir], capture_output=True, text=True)
    if res.returncode != 0:
        raise RecordingError(res.stderr.strip().removeprefix("tandem-record-derive: ") or
                             f"tandem-record-derive failed with exit code {res.returncode}")
    with open(os.path.join(out_dir, "summary.json")) as f:
        return json.load(f)


def trajectory(rec):
    """(columns, rows) of the plant's trajectory.csv as derive() writes it from the recording."""
    with tempfile.TemporaryDirectory(prefix="tandem-derive-") as out:
        derive(rec, out)
        with open(os.path.join(out, "trajectory.csv"), newline="") as f:
            reader = csv.reader(f)
            columns = next(reader)
            rows = [[float(v) for v in row] for row in reader]
    return columns, rows
