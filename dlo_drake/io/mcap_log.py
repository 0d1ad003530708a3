"""The run log: one MCAP file per closed-loop run, for Foxglove and for reports and replays.

The log is written and read by four modules, re-exported here so that
``from dlo_drake.io.mcap_log import read_run, McapLogger`` keeps working:

- `dlo_drake.io.mcap_schemas`: the topics, their schemas and the file's metadata (the format);
- `dlo_drake.io.mcap_writer`: `RunLogWriter`, which writes a log sample by sample, crash-safe;
- `dlo_drake.io.mcap_logger`: `McapLogger`, the Drake system that samples a Diagram into it;
- `dlo_drake.io.mcap_reader`: `read_run` and friends, which need no pydrake.

Importing this module imports pydrake (for `McapLogger`); a reader without pydrake imports
`dlo_drake.io.mcap_reader`.
"""

from dlo_drake.io.mcap_logger import McapLogger
from dlo_drake.io.mcap_reader import AnnotatedFrame, last_camera_frame, read_run, schema_names
from dlo_drake.io.mcap_schemas import (
    ANNOTATIONS_TOPIC,
    CAMERA_TOPIC,
    COMMAND_TOPIC,
    FORMAT,
    GRIPPERS_TOPIC,
    METRICS_TOPIC,
    PLAN_TOPIC,
    SCENE_TOPIC,
)
from dlo_drake.io.mcap_writer import RunLogWriter

__all__ = [
    "ANNOTATIONS_TOPIC",
    "CAMERA_TOPIC",
    "COMMAND_TOPIC",
    "FORMAT",
    "GRIPPERS_TOPIC",
    "METRICS_TOPIC",
    "PLAN_TOPIC",
    "SCENE_TOPIC",
    "AnnotatedFrame",
    "McapLogger",
    "RunLogWriter",
    "last_camera_frame",
    "read_run",
    "schema_names",
]
