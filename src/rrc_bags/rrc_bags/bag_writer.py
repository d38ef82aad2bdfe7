"""The writer of every rrcsim bag: rosbags' rosbag2 Writer (MCAP, metadata v9, as Jazzy writes
it) with one difference: the bag names the ROS 2 distribution the graph ran on (`ros_distro`,
in metadata.yaml and in the MCAP file's `rosbag2` metadata record), where rosbags writes its own
name ("rosbags"). Uses rosbags only, never rclpy."""

from __future__ import annotations

import functools
import os
import re
from importlib import metadata as importlib_metadata

from rosbags.rosbag2 import StoragePlugin, Writer

__all__ = ["BagWriter", "ros_distro"]

ROSBAGS_DISTRO_LINE = (
    "ros_distro: rosbags"  # what rosbags' Writer.close puts in both copies of the metadata
)
TYPES_DISTRO = (
    "jazzy"  # the typestore every rrcsim bag uses (bag_tools.TYPESTORE: Stores.ROS2_JAZZY)
)


@functools.lru_cache(maxsize=1)
def ros_distro() -> str:
    """The ROS 2 distribution of this environment: $ROS_DISTRO (a sourced ROS install sets it),
    else the one the installed rclpy wheel is built for (ros-<distro>-rclpy), else the types'."""
    env = os.environ.get("ROS_DISTRO", "").strip()
    if env:
        return env
    for dist in importlib_metadata.distributions():
        match = re.fullmatch(r"ros-([a-z]+)-rclpy", (dist.metadata["Name"] or "").lower())
        if match:
            return match.group(1)
    return TYPES_DISTRO


def _with_distro(text: str, distro: str) -> str:
    lines = text.split("\n")
    hits = [i for i, ln in enumerate(lines) if ln.strip() == ROSBAGS_DISTRO_LINE]
    if len(hits) != 1:
        raise RuntimeError(
            f"rosbags wrote {len(hits)} '{ROSBAGS_DISTRO_LINE}' lines, expected 1 (has its Writer "
            f"changed?)"
        )
    lines[hits[0]] = lines[hits[0]].replace("rosbags", distro)
    return "\n".join(lines)


class BagWriter(Writer):
    """rosbags.rosbag2.Writer, MCAP and version 9 by default, whose metadata names ros_distro()."""

    def __init__(
        self,
        path,
        *,
        version: int = 9,
        storage_plugin: StoragePlugin = StoragePlugin.MCAP,
        distro: str | None = None,
    ):
        super().__init__(path, version=version, storage_plugin=storage_plugin)
        self.distro = distro or ros_distro()

    def close(self) -> None:
        storage = self.storage
        if storage is not None:
            close_storage = storage.close
            storage.close = lambda version, text: close_storage(
                version, _with_distro(text, self.distro)
            )
        super().close()
        text = _with_distro(self.metapath.read_text("utf8"), self.distro)
        tmp = self.metapath.with_suffix(".yaml.tmp")
        tmp.write_text(text, "utf8")
        tmp.replace(self.metapath)
