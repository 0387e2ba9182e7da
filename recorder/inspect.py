"""``rovlock info``: what a recording holds, finished or truncated.

``summarize(recording) -> dict`` gathers, in one pass over the messages (only events and
tracker outputs are deserialised): the acquisition fields and the rest of the session
metadata, the duration, per-topic counts and rates, the frames recorded and the frames
the tracker processed, the gaps in the frame sequence, the lock segments (from
``lock_start`` to the event that ended them) with their ROI and tracker, the events, the
drops, and whether the file is truncated.  ``format_text(summary)`` prints it for people.
"""

from __future__ import annotations

import json
from collections import Counter
from typing import Any

from recorder.read.reader import CAMERA_TOPICS, Damage, RawMessage, Recording

#: events after which the vehicle no longer holds the lock (neutral until locked again)
SEGMENT_END = ("lock_stop", "track_lost", "link_lost", "estop", "disk_error")
#: at most this many events in the text output (all of them in --json)
TEXT_EVENTS = 40


def _detail(text: str) -> Any:
    try:
        return json.loads(text)
    except ValueError:
        return text


def summarize(rec: Recording) -> dict[str, Any]:
    meta = rec.metadata
    first: dict[str, int] = {}
    last: dict[str, int] = {}
    counts: Counter[str] = Counter()
    frame_seqs: list[int] = []
    events: list[dict[str, Any]] = []
    tracked: Counter[str] = Counter()
    failures: Counter[str] = Counter()
    track_seqs: set[int] = set()
    for m in rec.raw(skip_damaged=True):
        counts[m.topic] += 1
        first.setdefault(m.topic, m.log_time)
        last[m.topic] = m.log_time
        if m.topic in CAMERA_TOPICS:
            frame_seqs.append(m.sequence)
        elif m.topic == "/lock/event":
            ev = _decoded(rec, m)
            if ev is None:
                continue
            events.append(
                {
                    "t_ns": m.log_time,
                    "kind": str(ev.kind),
                    "frame_seq": int(ev.frame_seq),
                    "detail": _detail(str(ev.detail)),
                }
            )
        elif m.topic == "/lock/track":
            tr = _decoded(rec, m)
            if tr is None:
                continue
            tracked[str(tr.tracker)] += 1
            track_seqs.add(int(tr.frame_seq))
            if not tr.ok:
                failures[str(tr.failure) or "unknown"] += 1
    start = min(first.values(), default=0)
    end = max(last.values(), default=0)
    topics = {}
    for topic, (typename, _) in sorted(rec.topics.items()):
        n = counts[topic]
        span = (last.get(topic, 0) - first.get(topic, 0)) / 1e9
        rate = (n - 1) / span if n > 1 and span > 0 else 0.0
        topics[topic] = {"type": typename, "count": n, "rate_hz": round(rate, 3)}
    drops = sum(
        int(e["detail"].get("dropped", 0))
        for e in events
        if e["kind"] == "drop" and isinstance(e["detail"], dict)
    )
    stats = rec.all_metadata.get("rovlock.stats")
    out: dict[str, Any] = {
        "file": str(rec.path),
        "bytes": rec.size,
        "truncated": rec.truncated,
        # from the recording's own start, as export, replay and check give it (the first
        # readable message is later when the first chunk is the damaged one)
        "damaged": [d.to_dict(rec.start_ns or start) for d in rec.damage],
        "stopped": rec.stopped,
        "readable_bytes": rec.salvaged_bytes,
        "recovered": rec.all_metadata.get("rovlock.recovery"),
        "acquisition": meta.get("acquisition", {}),
        "tracker": meta.get("tracker", {}),
        "gains": meta.get("gains", {}),
        "vehicle": meta.get("vehicle", {}),
        "video": meta.get("video", {}),
        "software": meta.get("software", {}),
        "notes": meta.get("notes", ""),
        "start_ns": start,
        "end_ns": end,
        "duration_s": round((end - start) / 1e9, 3),
        "messages": sum(counts.values()),
        "topics": topics,
        "frames": _frames(frame_seqs, track_seqs),
        "tracker_outputs": {"by_tracker": dict(tracked), "failures": dict(failures)},
        "segments": _segments(events, start, end),
        "event_counts": dict(Counter(e["kind"] for e in events)),
        "events": [dict(e, t_s=round((e["t_ns"] - start) / 1e9, 3)) for e in events],
        "drops": stats["drops"] if isinstance(stats, dict) and "drops" in stats else drops,
    }
    return out


def _decoded(rec: Recording, m: RawMessage) -> Any:
    """The message, or None when its bytes do not decode (noted as damage)."""
    try:
        return rec.deserialize(m.data, m.typename)
    except Exception as exc:  # noqa: BLE001 - bad bytes in a message are damage, not a crash
        why = f"a {m.typename} does not decode ({exc})"
        rec.damage.append(Damage("message", -1, m.log_time, m.log_time, why, name=m.topic))
        return None


def _frames(seqs: list[int], track_seqs: set[int]) -> dict[str, Any]:
    gaps = []
    for a, b in zip(seqs, seqs[1:], strict=False):
        if b > a + 1:
            gaps.append({"after": a, "missing": b - a - 1})
    recorded = len(seqs)
    processed = len(track_seqs)
    return {
        "recorded": recorded,
        "first_seq": seqs[0] if seqs else None,
        "last_seq": seqs[-1] if seqs else None,
        "gaps": gaps,
        "missing": sum(g["missing"] for g in gaps),
        "processed": processed,
        "processed_ratio": round(processed / recorded, 4) if recorded else 0.0,
    }


def _segments(events: list[dict[str, Any]], start: int, end: int) -> list[dict[str, Any]]:
    segments: list[dict[str, Any]] = []
    current: dict[str, Any] | None = None
    for e in events:
        if e["kind"] == "lock_start":
            if current is not None:
                _close(current, e, "lock_start", start)
                segments.append(current)
            d = e["detail"] if isinstance(e["detail"], dict) else {}
            current = {
                "start_s": round((e["t_ns"] - start) / 1e9, 3),
                "start_ns": e["t_ns"],
                "start_frame": e["frame_seq"],
                "roi": d.get("roi"),
                "tracker": d.get("tracker"),
                "params": d.get("params"),
                "seeds": d.get("seeds"),
            }
        elif e["kind"] in SEGMENT_END and current is not None:
            _close(current, e, e["kind"], start)
            segments.append(current)
            current = None
    if current is not None:
        current.update(end_s=round((end - start) / 1e9, 3), end_frame=None, ended_by="end of file")
        current["duration_s"] = round(current["end_s"] - current["start_s"], 3)
        segments.append(current)
    return segments


def _close(seg: dict[str, Any], e: dict[str, Any], why: str, start: int) -> None:
    seg.update(end_s=round((e["t_ns"] - start) / 1e9, 3), end_frame=e["frame_seq"], ended_by=why)
    seg["duration_s"] = round(seg["end_s"] - seg["start_s"], 3)


def format_text(s: dict[str, Any]) -> str:
    acq = s["acquisition"]
    lines = [f"{s['file']}  ({s['bytes']} bytes)"]
    if s["truncated"]:
        why = f": {s['stopped']}" if s["stopped"] else ""
        lines.append(
            f"  TRUNCATED (unfinished recording{why}); read {s['readable_bytes']} bytes of "
            f"{s['bytes']}; salvage with: rovlock recover {s['file']}"
        )
    for d in s["damaged"]:
        lines.append(f"  DAMAGED      {d['text']}")
    if s["damaged"]:
        lines.append(
            f"               the damaged parts are left out below; salvage the rest "
            f"with: rovlock recover {s['file']} -o OUT.mcap"
        )
    if s["recovered"]:
        r = s["recovered"]
        lines.append(f"  recovered from {r.get('source')} ({r.get('stopped') or 'complete'})")
        for skipped in r.get("skipped") or []:
            lines.append(f"    left out   damaged {skipped}")
    if acq:
        lines.append(
            f"  acquisition  {acq.get('name')}: disturbance {acq.get('disturbance')}, object "
            f"{acq.get('object')}, tracker {acq.get('tracker')}, repeat {acq.get('repeat')}"
        )
    tr = s["tracker"]
    if tr:
        lines.append(
            f"  tracker      {tr.get('name')} params {tr.get('params')} seeds {tr.get('seeds')}"
        )
    if s["gains"]:
        axes = sorted(s["gains"], key=lambda a: ("xyzr".find(a) % 5, a))
        g = ", ".join(f"{a} kp {s['gains'][a]['kp']:g} ki {s['gains'][a]['ki']:g}" for a in axes)
        lines.append(f"  gains        {g}")
    if s["vehicle"]:
        v = dict(s["vehicle"])
        params = v.pop("params", None) or {}
        items = [f"{k} {val}" for k, val in v.items()] + [f"{k} {val}" for k, val in params.items()]
        lines.append("  vehicle      " + ", ".join(items))
    sw = s["software"]
    if sw:
        lines.append("  software     " + ", ".join(f"{k} {v}" for k, v in sw.items()))
    if s["notes"]:
        lines.append(f"  notes        {s['notes']}")
    lines.append(f"  duration     {s['duration_s']:.3f} s, {s['messages']} messages")
    lines.append("  topics")
    for topic, t in s["topics"].items():
        lines.append(f"    {topic:<26} {t['type']:<36} {t['count']:>7}  {t['rate_hz']:8.2f} Hz")
    f = s["frames"]
    lines.append(
        f"  frames       {f['recorded']} recorded (seq {f['first_seq']}..{f['last_seq']}), "
        f"{f['processed']} processed by the tracker ({100 * f['processed_ratio']:.1f} %)"
    )
    if f["gaps"]:
        shown = ", ".join(f"{g['missing']} after {g['after']}" for g in f["gaps"][:10])
        more = f" (+{len(f['gaps']) - 10} more)" if len(f["gaps"]) > 10 else ""
        lines.append(f"  gaps         {f['missing']} frames missing: {shown}{more}")
    else:
        lines.append("  gaps         none")
    fails = s["tracker_outputs"]["failures"]
    if fails:
        lines.append("  failures     " + ", ".join(f"{k} {v}" for k, v in sorted(fails.items())))
    lines.append(f"  drops        {s['drops']}")
    lines.append(f"  lock segments ({len(s['segments'])})")
    for seg in s["segments"]:
        lines.append(
            f"    {seg['start_s']:8.3f} s .. {seg['end_s']:8.3f} s  {seg['tracker']}  roi "
            f"{seg['roi']}  ended by {seg['ended_by']}"
        )
    counts = ", ".join(f"{k} {v}" for k, v in sorted(s["event_counts"].items())) or "none"
    lines.append(f"  events       {counts}")
    for e in s["events"][:TEXT_EVENTS]:
        detail = json.dumps(e["detail"]) if not isinstance(e["detail"], str) else e["detail"]
        lines.append(f"    {e['t_s']:8.3f} s  {e['kind']:<14} frame {e['frame_seq']:>6}  {detail}")
    if len(s["events"]) > TEXT_EVENTS:
        lines.append(f"    ... {len(s['events']) - TEXT_EVENTS} more (see --json)")
    return "\n".join(lines)
