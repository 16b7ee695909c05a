"""Record a run as a ROS 2 bag (rosbags writer) and read it back; ROS tools and Foxglove replay it.

Timestamps are sim time in nanoseconds; every message is CDR-serialised with the typestore that
defines it (DetectedObject included, its definition is stored in the bag). Storage is rosbag2's
sqlite3 (`.db3`, the ROS 2 default) or MCAP (`storage="mcap"`, what Foxglove opens most directly).
"""

from pathlib import Path

from rosbags.rosbag2 import Reader, StoragePlugin, Writer, WriterError

from hw2lib import safe_io
from hw2lib.ros import messages as M


class BagRecorder:
    """Writes every message published on `graph` (or only `topics`) to a new bag directory `path`.

    Messages are written as they are published (nothing is kept in memory); `close()` writes the
    bag's metadata.yaml, so call it in a `finally` (Robot.close does): an interrupted run then
    leaves a bag every reader opens. The folder is created exclusively, so of two runs writing one
    path the second fails at once (FileExistsError) instead of mixing messages."""

    STORAGE = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}

    def __init__(self, path, graph, topics=None, storage: str = "sqlite3"):
        if not str(path).strip():
            raise safe_io.SafeIOError("bag path '': expected a name for the new bag folder")
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f"{self.path}: a bag (or file) already exists there; choose a new path")
        if storage not in self.STORAGE:
            raise ValueError(f"bag storage {storage!r}: expected one of {', '.join(self.STORAGE)}")
        self.topics = set(topics) if topics else None
        self.writer = Writer(self.path, version=9, storage_plugin=self.STORAGE[storage])
        try:
            self.writer.open()
        except WriterError:
            raise FileExistsError(f"{self.path}: another run created this bag first; choose a new path") from None
        self.connections = {}
        self.count = 0
        self.graph = graph
        graph.listeners.append(self.on_message)

    def on_message(self, topic, msg, t):
        if self.topics is not None and topic not in self.topics:
            return
        data = M.serialize(msg)
        with safe_io.critical():  # a message goes into the bag whole
            conn = self.connections.get(topic)
            if conn is None:
                conn = self.connections[topic] = self.writer.add_connection(topic, M.msgtype(msg),
                                                                            typestore=M.TYPESTORE)
            self.writer.write(conn, int(round(t * 1e9)), data)
            self.count += 1

    def close(self):
        if self.on_message in self.graph.listeners:
            self.graph.listeners.remove(self.on_message)
        if self.writer is not None:
            with safe_io.critical():
                self.writer.close()
            self.writer = None


    def discard(self):
        """Close and delete the bag (the folder this recorder created): what a failed run leaves."""
        import shutil

        self.close()
        shutil.rmtree(self.path, ignore_errors=True)


def read_bag(path) -> dict[str, list]:
    """{topic: [(t_seconds, message), ...]} of a ROS 2 bag, deserialised with the workbook's typestore."""
    out: dict[str, list] = {}
    with Reader(Path(path)) as reader:
        for conn, timestamp, raw in reader.messages():
            out.setdefault(conn.topic, []).append((timestamp * 1e-9, M.deserialize(raw, conn.msgtype)))
    return out


def bag_topics(path) -> dict[str, tuple[str, int]]:
    """{topic: (message type, message count)} from the bag's metadata."""
    with Reader(Path(path)) as reader:
        return {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
