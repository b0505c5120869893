"""Open any ROS recording with ``rosbags``: ``.bag``, ROS 2 bag folders, bare ``.mcap``/``.db3``.

``rosbags``' ``AnyReader`` reads ROS 1 bags and ROS 2 bag folders (with their
``metadata.yaml``); a bare ``.mcap`` or ``.db3`` file (no ``metadata.yaml``)
is read with the storage readers of ``rosbags.rosbag2`` directly. Every error
of the readers becomes one ``ValueError`` naming the file.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

__all__ = ["BagFile", "is_bag"]

_NEEDS_ROSBAGS = "reading ROS bags needs rosbags: pip install 'local-procrustes[ros]'"


def is_bag(path: Path) -> bool:
    """Whether `path` looks like a ROS recording (by name, or a folder with metadata.yaml)."""
    path = Path(path)
    if path.is_dir():
        return (path / "metadata.yaml").exists()
    return path.suffix.lower() in (".bag", ".mcap", ".db3")


def _corrupt(path: Path, err: BaseException) -> ValueError:
    detail = " ".join(str(a) for a in err.args) or type(err).__name__
    return ValueError(f"{path}: cannot read the recording (truncated or corrupt?): {detail}")


class BagFile:
    """A ROS recording opened for reading (a context manager).

    Attributes
    ----------
    connections : list
        ``rosbags`` connections (``topic``, ``msgtype``, ``msgcount``, ``id``).
    ros1 : bool
        ROS 1 serialisation (else ROS 2 CDR).
    format : str
        ``"ros1"``, ``"ros2-mcap"``, ``"ros2-sqlite3"``, ``"mcap"`` or ``"db3"``.
    """

    def __init__(self, path) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise FileNotFoundError(f"{self.path}: no such file or bag folder")
        self._reader = None
        self._storage = None

    def __enter__(self) -> BagFile:
        try:
            from rosbags.highlevel import AnyReader
            from rosbags.typesys import Stores, get_typestore
        except ImportError as err:  # pragma: no cover - depends on the environment
            raise ImportError(_NEEDS_ROSBAGS) from err
        path = self.path
        try:
            if path.is_dir() or path.suffix.lower() == ".bag":
                if path.is_dir() and not (path / "metadata.yaml").exists():
                    raise ValueError(
                        f"{path} is a folder without metadata.yaml: not a ROS 2 bag "
                        "(give the .mcap or .db3 file inside it)"
                    )
                store = Stores.ROS1_NOETIC if path.suffix.lower() == ".bag" else Stores.ROS2_HUMBLE
                self._reader = AnyReader([path], default_typestore=get_typestore(store))
                self._reader.open()
                self.connections = list(self._reader.connections)
                self.ros1 = not self._reader.is2
                self.typestore = self._reader.typestore
                self.format = "ros1" if self.ros1 else self._ros2_storage(path)
            else:
                self._open_bare(path, get_typestore(Stores.ROS2_HUMBLE))
        except ValueError as err:
            if "cannot read the recording" in str(err) or "metadata.yaml" in str(err):
                raise
            raise _corrupt(path, err) from None
        except Exception as err:  # rosbags' ReaderError, AnyReaderError, struct errors, ...
            if isinstance(err, (FileNotFoundError, PermissionError, ImportError)):
                raise
            raise _corrupt(path, err) from None
        return self

    @staticmethod
    def _ros2_storage(path: Path) -> str:
        return "ros2-mcap" if any(path.glob("*.mcap")) else "ros2-sqlite3"

    def _open_bare(self, path: Path, default) -> None:
        from rosbags.rosbag2.storage_mcap import McapReader
        from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader
        from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

        suffix = path.suffix.lower()
        if suffix not in (".mcap", ".db3"):
            raise ValueError(f"{path}: not a ROS recording (.bag, .mcap, .db3 or a bag folder)")
        storage = (McapReader if suffix == ".mcap" else Sqlite3Reader)(path)
        storage.open()
        self._storage = storage
        self.connections = list(storage.connections)
        self.ros1 = False
        self.format = suffix[1:]
        types: dict = {}
        for conn in self.connections:
            fmt = getattr(conn.msgdef.format, "name", "NONE")
            if fmt == "MSG" and conn.msgdef.data:
                types.update(get_types_from_msg(conn.msgdef.data, conn.msgtype))
            elif fmt == "IDL" and conn.msgdef.data:
                types.update(get_types_from_idl(conn.msgdef.data))
        store = get_typestore(Stores.EMPTY)
        store.register(default.fielddefs)
        store.register(types)
        self.typestore = store

    def __exit__(self, *exc) -> None:
        if self._reader is not None:
            self._reader.close()
        if self._storage is not None:
            self._storage.close()

    def messages(self, connections) -> Iterator[tuple[object, int, bytes]]:
        """``(connection, log time in ns, raw bytes)`` of `connections`, in log-time order."""
        source = self._reader if self._reader is not None else self._storage
        try:
            yield from source.messages(connections=connections)
        except Exception as err:
            raise _corrupt(self.path, err) from None

    def deserialize(self, raw: bytes, msgtype: str):
        """One message, decoded by ``rosbags``."""
        try:
            if self.ros1:
                return self.typestore.deserialize_ros1(raw, msgtype)
            return self.typestore.deserialize_cdr(raw, msgtype)
        except Exception as err:
            raise _corrupt(self.path, err) from None
