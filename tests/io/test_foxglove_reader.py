"""A run log as Foxglove reads it: Foxglove's own MCAP library (@mcap/core's indexed reader, CRCs
checked, @mcap/support's decompression and protobuf decoding from the schemas in the log) on
the log of U1 on the simulated arms, through `tests/foxglove/read_mcap.mjs`.

Needs Node.js and npm; the pinned packages of tests/foxglove/package-lock.json are installed
from the npm registry on first use (`npm ci`, into tests/foxglove/node_modules)."""

import collections
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

ROOT = Path(__file__).parents[2]
NODE_DIR = ROOT / "tests" / "foxglove"
JOINT_FIELDS = (
    "position_measured",
    "position_commanded",
    "velocity_estimated",
    "torque_measured",
    "torque_external",
)


@pytest.fixture(scope="module")
def foxglove(tmp_path_factory) -> dict:
    """What read_mcap.mjs reads in the log of a U1 run on the simulated arms, and the log."""
    if shutil.which("node") is None or shutil.which("npm") is None:
        pytest.skip("Node.js and npm are needed (Debian: apt install nodejs npm)")
    if not (NODE_DIR / "node_modules" / "@mcap" / "core").is_dir():
        subprocess.run(
            ["npm", "ci", "--no-audit", "--no-fund"],
            cwd=NODE_DIR, check=True, capture_output=True, timeout=600,
        )  # fmt: skip
    out = tmp_path_factory.mktemp("u1")
    subprocess.run(
        [sys.executable, "-m", "dlo_drake.cli", "run", ROOT / "diagrams" / "iiwa_sim.yaml",
         "--scenario", "U1", "--out", out, "--quiet"],
        cwd=ROOT, check=True, capture_output=True, timeout=600,
    )  # fmt: skip
    read = subprocess.run(
        ["node", "read_mcap.mjs", out / "run.mcap"],
        cwd=NODE_DIR, check=True, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    return {"log": out / "run.mcap", **json.loads(read.stdout)}


def test_foxglove_reads_every_message_of_every_topic_with_its_schema(foxglove):
    """Every topic, message count and schema the Python mcap library sees, Foxglove's reader
    sees too (CRCs valid), and the log's statistics count them all."""
    counts, schemas = collections.Counter(), {}
    with open(foxglove["log"], "rb") as stream:
        for schema, channel, _ in make_reader(stream).iter_messages():
            counts[channel.topic] += 1
            schemas[channel.topic] = schema.name
    topics = foxglove["topics"]
    assert {topic: entry["count"] for topic, entry in topics.items()} == dict(counts)
    assert {topic: entry["schema"] for topic, entry in topics.items()} == schemas
    assert foxglove["statistics_message_count"] == sum(counts.values())
    assert {"/arms/left/joints", "/arms/right/joints", "/arms/transforms", "/dlo/scene"} <= set(
        topics
    )


def test_foxglove_decodes_the_scene_and_the_joint_samples(foxglove):
    """The 3D scene decodes from the log's own protobuf schema: both arms' links in their frames
    and the table in the world frame; each joint sample holds 7 numbers per field."""
    entities = {entity["id"]: entity for entity in foxglove["scene_entities"]}
    for side in ("left", "right"):
        for link in range(8):
            name = f"iiwa_{side}::iiwa_link_{link}"
            assert entities[name]["frame_id"] == name and entities[name]["cylinders"] >= 1
    table = entities["table::table_top"]
    assert table["frame_id"] == "world" and len(table["cubes"]) == 1
    assert table["cubes"][0]["size"][2] > 0
    for side in ("left", "right"):
        sample = foxglove["first_json"][f"/arms/{side}/joints"]
        assert all(len(sample[field]) == 7 for field in JOINT_FIELDS)
