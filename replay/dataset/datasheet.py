"""The datasheet (README.md) of a published dataset: a dataset card, from its manifest.

Laid out as a Hugging Face dataset card: a YAML header (license, pretty name, tags, size
category, the ``croissant.json`` beside it), then the summary, the structure (files and
names, manifest fields, topics and types), how it was made (collection, annotations,
personal information), how to load it (rosbags, mcap, rovlock, mlcroissant, Foxglove
with the shipped layout, ROS 2 and ROS 1), how to verify it, the results table of the
live runs (``replay.report.tables``' table of the paper), limitations, license and citation.
"""

from __future__ import annotations

from collections import Counter
from typing import Any

TOPIC_NOTES = {
    "/camera/image/compressed": "camera frames as JPEG (q90), exactly what the tracker decoded",
    "/camera/video": "camera frames as H.264 (Annex B, one frame a message), as streamed",
    "/camera/camera_info": "camera size and intrinsics, where known",
    "/vehicle/imu": "attitude (orientation, rates) from MAVLink ATTITUDE",
    "/vehicle/mavlink": "raw MAVLink frames in and out",
    "/lock/track": "tracker output per processed frame (frame_seq, ok, failure, box)",
    "/lock/deviation": "reference and current box, dX, dY, dS, yaw, reference yaw, dYaw",
    "/lock/command": "MANUAL_CONTROL x, y, z, r sent, P and I terms, saturation",
    "/lock/annotations": "boxes for Foxglove: reference red, tracked blue",
    "/lock/event": "lock start/stop, track lost, link lost, e-stop, gains, marks, drops",
    "/sim/truth": "simulator only: true pose and true target box",
}

MANIFEST_NOTES = (
    ("file", "path of the recording, relative to this folder"),
    ("acquisition, experiment", "the name without .mcap; the table row, e.g. no-disturb-s"),
    ("disturbance, object, tracker, repeat", "the fields of the name"),
    ("simulator", "true for recordings of rovlock's simulator (they have /sim/truth)"),
    ("schema_version", "version of the message definitions and session metadata"),
    ("sha256, bytes", "checksum and size of the file"),
    ("start_ns, duration_s", "first message log time (ns since the epoch), length (s)"),
    ("frames, camera_topic", "camera messages recorded and their topic"),
    ("lock_segments, processed_frames", "lock_start events; frames the live tracker processed"),
    (
        "fail, fail_reason, first_failed_frame",
        "the verdict of the recorded run: the position lock failed (replay/verdict.py)",
    ),
    ("verdict", "truth (the simulator's) or stop+error (no truth: the stop or the error rule)"),
    ("tracker_fail, tracker_fail_reason", "the tracker lost the target while the lock held it"),
    ("stop_class", "the stop judged by the truth: right, false, unclear; empty: no stop"),
    ("criterion_fail, criterion_fail_reason", "the failure criterion before issue 24"),
    ("median_position_error_px", "median sqrt(dX^2 + dY^2) over the processed frames"),
    ("median_yaw_error_rad", "median |dYaw| over the processed frames"),
    ("drops", "records the recorder had to drop (queue full); normally 0"),
    ("operator", "who ran the session (the session metadata's operator name)"),
    ("discarded", "true: discarded on the campaign's verdict card (kept on disk, not reported)"),
)


def _results_table(rows: list[dict[str, Any]]) -> str:
    from replay.report.tables import build_summary, paper_table, to_markdown

    rows = [r for r in rows if not r.get("discarded")] or rows[:0]
    if not rows:
        return "(every run was discarded on its verdict card)\n"
    summary = build_summary(
        [
            {
                **r,
                "recording": r["file"],
                "pace": "live",
                "experiment": r.get("experiment") or r["acquisition"],
                "tracker": r.get("tracker") or "?",
                "fail": bool(r.get("fail")),
            }
            for r in rows  # those discarded on the verdict card are not results
        ]
    )
    for col in ("median_position_error_px", "median_yaw_error_rad"):
        summary[col] = summary[col].astype(float)
    return to_markdown(paper_table(summary))


def _counts(rows: list[dict[str, Any]], key: str) -> str:
    c = Counter(str(r.get(key) or "?") for r in rows)
    return ", ".join(f"{k} ({n})" for k, n in sorted(c.items()))


def _yaml_header(manifest: dict[str, Any], card: dict[str, Any]) -> list[str]:
    n = len(manifest["recordings"])
    size = "n<1K" if n < 1000 else "1K<n<10K"
    lic = str(card.get("license", "")).rstrip("/").rsplit("/", 1)[-1] or "other"
    from replay.dataset.croissant import LICENSE_URLS

    spdx = next((k for k, v in LICENSE_URLS.items() if v == card.get("license")), lic)
    return [
        "---",
        f"license: {spdx.lower()}",
        f"pretty_name: {card.get('name', manifest['dataset'])}",
        *("tags:", "- robotics", "- underwater", "- visual-tracking", "- mcap", "- bluerov2"),
        *("task_categories:", "- robotics", "- object-detection"),
        *("size_categories:", f"- {size}"),
        "configs:",
        "- config_name: recordings",
        "  data_files: manifest.csv",
        "---",
    ]


def render(manifest: dict[str, Any], card: dict[str, Any] | None = None) -> str:
    """The README.md text (``card``: the croissant.json document, for license, creators
    and citation)."""
    from replay.dataset.names import DATASHEET_MARK

    card = card or {}
    head = [*(_yaml_header(manifest, card) if card else []), DATASHEET_MARK]
    return "\n".join(head) + "\n" + _body(manifest, card)


def _loading(example: str) -> list[str]:
    return [
        "## How to load it",
        "",
        "Python, with [rosbags](https://gitlab.com/ternaris/rosbags) (no ROS install):",
        "",
        "```python",
        "from pathlib import Path",
        "from rosbags.highlevel import AnyReader",
        "from rosbags.typesys import Stores, get_typestore",
        "",
        f"with AnyReader([Path('{example}')],",
        "               default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:",
        "    conns = [c for c in reader.connections if c.topic == '/lock/deviation']",
        "    for conn, log_time, raw in reader.messages(connections=conns):",
        "        msg = reader.deserialize(raw, conn.msgtype)",
        "        print(log_time, msg.frame_seq, msg.dx, msg.dy, msg.dyaw)",
        "```",
        "",
        "With the [mcap](https://pypi.org/project/mcap/) library alone (raw CDR bytes; the",
        "`.msg` schemas are embedded in each file):",
        "",
        "```python",
        "from mcap.reader import make_reader",
        f"with open('{example}', 'rb') as f:",
        "    reader = make_reader(f)",
        "    for schema, channel, message in reader.iter_messages(topics=['/lock/command']):",
        "        print(channel.topic, message.log_time, len(message.data))",
        "```",
        "",
        "With rovlock (`pip install rovlock`): typed records, replay and export:",
        "",
        "```python",
        "from recorder.read.reader import open_recording",
        f"with open_recording('{example}') as rec:",
        "    for r in rec.records(topics=['/lock/deviation']):",
        "        print(r.frame_seq, r.dx, r.dy, r.ds, r.dyaw)",
        "```",
        "",
        "`rovlock replay . --trackers all` re-runs every tracker on the recorded frames;",
        "`rovlock export FILE.mcap --to rerun -o FILE.rrd` makes a Rerun recording with",
        "the boxes drawn on the camera.",
        "",
        "As an ML dataset, with [mlcroissant](https://pypi.org/project/mlcroissant/) and the",
        "`croissant.json` of this folder (one record per recording, and the per-run results",
        "of any replay or bench summary here):",
        "",
        "```python",
        "import mlcroissant as mlc",
        "ds = mlc.Dataset(jsonld='croissant.json')",
        "for record in ds.records('recordings'):",
        "    print(record['recordings/acquisition'], record['recordings/fail'])",
        "```",
        "",
        "Foxglove: open a `.mcap` file (File > Open local file), then Layouts > Import from",
        "file > `foxglove-layout.json`: the camera with `/lock/annotations` drawn on it (the",
        "reference box red, the tracked box blue), plots of dX, dY, dS, dYaw and of the four",
        "commands, the events, and on simulator recordings the true pose.",
        "",
        "ROS 2: `ros2 bag info FILE.mcap` and `ros2 bag play FILE.mcap` read the files",
        "directly (mcap storage plugin); subscribers of `rovlock_msgs` topics need a",
        "`rovlock_msgs` package built from the `.msg` files. A bag folder with",
        "`metadata.yaml` (mcap or sqlite3 storage): `rovlock export FILE.mcap --to rosbag2`",
        "or `--to rosbag2-sqlite3`.",
        "",
        "ROS 1: `rovlock export FILE.mcap --to rosbag1` writes `FILE.bag` with ROS 1",
        "definitions and MD5 sums; `rosbag info` and `rosbag play` read it.",
        "",
    ]


def _body(manifest: dict[str, Any], card: dict[str, Any]) -> str:
    from recorder.typestore import TOPIC_TYPES

    rows = manifest["recordings"]
    name = manifest["dataset"]
    hours = sum(float(r.get("duration_s") or 0) for r in rows) / 3600
    size_gb = sum(int(r.get("bytes") or 0) for r in rows) / 1e9
    sims = sum(1 for r in rows if r.get("simulator"))
    topic_use: Counter[str] = Counter()
    for r in rows:
        topic_use[r.get("camera_topic") or ""] += 1
    example = rows[0]["file"]
    crit = manifest.get("failure_criterion", {})
    lines = [
        f"# {name}: BlueROV2 vision-based position-locking recordings",
        "",
        "## Dataset summary",
        "",
        f"{len(rows)} recordings, {hours:.2f} h, {size_gb:.2f} GB"
        f" ({sims} from rovlock's simulator, {len(rows) - sims} from a vehicle),"
        f" written by {manifest['generated_by']}; message and metadata schema"
        f" version {manifest['schema_version']}.",
        "",
        "Each recording is one session of rovlock locking a BlueROV2 (ArduSub) on a target",
        'with one of the seven OpenCV trackers of Safa et al., "Benchmarking Online Object',
        'Trackers for Underwater Robot Position Locking Applications": the operator draws a',
        "box, the tracker follows the target in the camera image, and four PI loops turn the",
        "box deviations (dX -> sway, dY -> heave, dS -> surge, dYaw -> yaw) into",
        "MANUAL_CONTROL commands, while the vehicle is disturbed (none, bubbles, or pushes).",
        "",
        f"- experiments: {_counts(rows, 'experiment')}",
        f"- trackers: {_counts(rows, 'tracker')}",
        f"- camera topics: {', '.join(f'{k} ({n})' for k, n in sorted(topic_use.items()))}",
        "",
        "## Dataset structure",
        "",
        "Each recording is one MCAP file (profile ros2, schemas ros2msg, messages CDR) named",
        "`{no|bubble|with}-disturb-{object}-{tracker}[-rN].mcap` (the paper's scheme):",
        "",
        "- disturbance `no`, `bubble` or `with`;",
        "- object `s` (the structure), `l` (the ladder) or a lowercase code of the lab's own;",
        "- tracker `boosting`, `mil`, `medianflow`, `mosse`, `tld`, `kcf`, `csrt`, or `truth`",
        "  (the simulator's oracle, simulator recordings only);",
        "- `-rN` (N >= 2) for the N-th repeat of the same experiment.",
        "",
        "Beside them: `manifest.json` / `manifest.csv` (below), `croissant.json` (the",
        "dataset in MLCommons Croissant 1.0), `foxglove-layout.json` (a Foxglove layout) and",
        "this card. There are no splits: each recording is one experiment run.",
        "",
        "`manifest.json` and `manifest.csv` list every recording:",
        "",
        "| field | meaning |",
        "|---|---|",
        *[f"| {k} | {v} |" for k, v in MANIFEST_NOTES],
        "",
        "### Topics and types",
        "",
        "| topic | type | content |",
        "|---|---|---|",
        *[f"| `{t}` | `{ty}` | {TOPIC_NOTES.get(t, '')} |" for t, ty in TOPIC_TYPES.items()],
        "",
        "The `rovlock_msgs` and `foxglove_msgs` definitions are embedded in every file (MCAP",
        "schemas), so no ROS package is needed to decode them. The session metadata is the",
        "MCAP metadata record `rovlock.session` (JSON values, `session.schema.json` of",
        "rovlock), the configuration the attachment `config.toml`.",
        "",
        "## How it was made",
        "",
        "Everything the controller saw and did is recorded: the camera frames exactly as the",
        "tracker decoded them (so any tracker can be replayed on them and give the same boxes),",
        "the attitude, every tracker output, deviation and command, the raw MAVLink, events,",
        "and the session metadata (tracker, parameters and seeds, PI gains, software and",
        "OpenCV versions, vehicle parameters, operator notes).",
        "",
        *_rai_lines(card),
        *_loading(example),
        "## Verifying",
        "",
        "`rovlock dataset check .` checks names, checksums and sizes against the manifest and",
        "`croissant.json`, that every file opens and is complete, that no `.part` is left, that",
        "the schema versions are known and that the layout shows every camera topic; it lists",
        "every problem and exits non-zero if there is one. Without rovlock: `sha256sum`",
        "against the manifest's `sha256` column.",
        "",
        "## Results of the recorded (live) runs",
        "",
        _results_table(rows).rstrip("\n"),
        "",
        "FAIL: the verdict of the recorded run (`replay/verdict.py`). On simulator",
        "recordings it is the truth's: the target out of the camera's view, or not",
        "overlapped by the box the lock held, for over 1 s, or the vehicle displaced beyond",
        "half its stand-off from the target for 3 s, or the lock stopped. Without truth it",
        "is the stop or the error rule of `replay/criterion.py` (error bound",
        f"{crit.get('error_bound', '?')} of the frame diagonal for more than",
        f"{crit.get('hold_s', '?')} s). The manifest's `criterion_fail` keeps the failure",
        "criterion's FAIL beside it. Any tracker can be re-run on these recordings with",
        "`rovlock replay`.",
        "",
        *_terms(card),
    ]
    return "\n".join(lines)


def _rai_lines(card: dict[str, Any]) -> list[str]:
    """Collection, annotations and personal information, as croissant.json says them."""
    fields = (
        ("Collection", "rai:dataCollection"),
        ("Time frame", "rai:dataCollectionTimeframe"),
        ("Annotations", "rai:dataAnnotationProtocol"),
        ("Personal and sensitive information", "rai:personalSensitiveInformation"),
    )
    return [x for title, key in fields if card.get(key) for x in (f"**{title}.** {card[key]}", "")]


def _terms(card: dict[str, Any]) -> list[str]:
    """Limitations, uses, license and citation (from croissant.json)."""
    if not card:
        return []
    creators = ", ".join(c.get("name", "") for c in card.get("creator", []))
    return [
        "## Limitations and biases",
        "",
        str(card.get("rai:dataLimitations", "")),
        "",
        str(card.get("rai:dataBiases", "")),
        "",
        f"Intended uses: {card.get('rai:dataUseCases', '')}",
        "",
        "## License",
        "",
        f"{card.get('license', '')}; creators: {creators}; version {card.get('version', '')},"
        f" published {card.get('datePublished', '')}; {card.get('url', '')}",
        "",
        "## Citation",
        "",
        "```bibtex",
        str(card.get("citeAs", "")),
        "```",
        "",
    ]
