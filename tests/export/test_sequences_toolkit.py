"""Against the toolkit nobody here wrote: the GOT-10k toolkit (``got10k`` on the package
index, a test extra) loads exported datasets with its own dataset classes, frame for
frame, and its own ``ExperimentGOT10k`` / ``ExperimentOTB`` reports on the results that
``rovlock replay --results-format`` writes.

Its ``LaSOT`` class cannot be used: in got10k 0.1.3 its constructor calls
``_check_integrity(root_dir, subset)``, which takes one argument (a TypeError on every
dataset); the LaSOT layout is checked by the round trip instead.
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from got10k.datasets import OTB, GOT10k
from got10k.experiments import ExperimentGOT10k, ExperimentOTB
from got10k.utils.metrics import center_error, rect_iou

from recorder import records as R
from recorder.read.reader import open_recording
from tests.support.sequences import boxes, files_in, frames, replay, rovlock, sim_recording

SEQ = "with-disturb-s-csrt-1"
#: The test hook: rovlock's summary columns against the toolkits' reports.  Switch it on
#: when the field's definitions of the scores land (branch ``verdicts``: success over
#: every frame where the truth is visible, no box = IoU 0); the column names may need to
#: follow that branch.  Until then the reports are checked against rovlock's per-frame
#: boxes scored with the toolkit's own functions (the tests below).
SUMMARY_HAS_FIELD_SCORES = True
SUMMARY_COLUMNS = {"ao": "ao", "sr": "sr50", "success_score": "success_auc",
                   "precision_score": "precision_20px"}  # fmt: skip


def otb_with_first_frame(score: float, frames: int, first: float) -> float:
    """OTB's one-pass evaluation counts the first frame, initialised on the ground truth
    (``boxes[0] = anno[0]`` in ``ExperimentOTB.report``): its IoU is 1 - eps, above 20 of
    the 21 thresholds (``first`` = 20/21 for success), its centre error 0 (``first`` = 1
    for precision).  rovlock scores the ``frames`` after the lock frame."""
    return (score * frames + first) / (frames + 1)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The simulator recording, its GOT-10k and OTB exports, each imported and replayed
    with the matching results format."""
    root = tmp_path_factory.mktemp("toolkit")
    rec = sim_recording(root)
    out = {"recording": rec}
    for fmt in ("got10k", "otb"):
        data = root / fmt / "val"  # GOT-10k's loader takes ROOT and a subset folder
        assert rovlock("export", rec, "--to", fmt, "-o", data) == 0
        assert rovlock("import", data, "-o", root / f"imported-{fmt}") == 0
        (imported,) = files_in(root / f"imported-{fmt}")
        replay([imported], root / f"replay-{fmt}", fmt)
        out[fmt], out[f"replay-{fmt}"], out[f"imported-{fmt}"] = (
            data,
            root / f"replay-{fmt}",
            imported,
        )
    return out


def _recorded(rec: Path) -> tuple[list[bytes], dict[int, R.TruthRecord]]:
    with open_recording(rec) as r:
        imgs = [f.data for f in r.records(["/camera/image/compressed"])]
        truth = {t.frame_seq: t for t in r.records(["/sim/truth"])}
    return imgs, truth


def _otb(root: Path) -> OTB:
    """The toolkit's own OTB class on our folder: its sequence lists are OTB's names, so
    ours is registered as one more version (download off: nothing is fetched)."""
    OTB._OTB__version_dict["rovlock"] = [SEQ]  # type: ignore[attr-defined]
    return OTB(str(root), version="rovlock", download=False)


def test_got10k_dataset_class_loads_frame_for_frame(dataset: dict[str, Path]) -> None:
    ds = GOT10k(str(dataset["got10k"].parent), subset="val", return_meta=True)
    assert ds.seq_names == [SEQ]
    img_files, anno, meta = ds[SEQ]
    imgs, truth = _recorded(dataset["recording"])
    assert len(img_files) == len(anno) == len(imgs) - 1  # from the lock frame on
    for i, path in enumerate(img_files):
        assert Path(path).read_bytes() == imgs[i + 1]  # the recorded JPEG bytes
        t = truth[i + 1]
        assert t.visible == (meta["absence"][i] == 0) == (meta["cover"][i] > 0)
        if t.visible:
            assert tuple(anno[i]) == t.box  # every float as recorded
    assert ast.literal_eval(meta["resolution"]) == (320, 240)
    assert meta["acquisition"] == "with-disturb-s-csrt"


def test_otb_dataset_class_loads_frame_for_frame(dataset: dict[str, Path]) -> None:
    ds = _otb(dataset["otb"])
    img_files, anno = ds[SEQ]
    imgs, truth = _recorded(dataset["recording"])
    assert [Path(p).read_bytes() for p in img_files] == imgs[1:]
    for i in range(len(anno)):
        t = truth[i + 1]
        assert (tuple(anno[i]) == t.box) if t.visible else np.isnan(anno[i]).all()


def _rovlock_boxes(
    dataset: dict[str, Path], fmt: str, tracker: str
) -> tuple[np.ndarray, np.ndarray]:
    """(boxes, truth) of every frame of the sequence, from rovlock's per-frame table:
    the lock frame first (the lock's box, its ground truth: the toolkits take it so)."""
    table = frames(dataset[f"replay-{fmt}"], tracker)
    with open_recording(dataset[f"imported-{fmt}"]) as r:
        first = next(t for t in r.records(["/sim/truth"]) if isinstance(t, R.TruthRecord))
    head = np.array([first.box])
    return np.vstack([head, boxes(table)]), np.vstack([head, boxes(table, "truth_")])


def test_got10k_report_on_rovlock_results(dataset: dict[str, Path], tmp_path: Path) -> None:
    out = dataset["replay-got10k"]
    exp = ExperimentGOT10k(
        str(dataset["got10k"].parent),
        subset="val",
        result_dir=str(out / "results"),
        report_dir=str(tmp_path / "reports"),
    )
    report = exp.report(["csrt", "kcf"])
    summary = pd.read_csv(out / "summary.csv").set_index("tracker")
    for tracker in ("csrt", "kcf"):
        got = report[tracker]["overall"]
        box, truth = _rovlock_boxes(dataset, "got10k", tracker)
        visible = ~np.isnan(truth).any(axis=1)
        # the toolkit's own IoU, bounded to the frame, over the frames after the first
        ious = rect_iou(np.nan_to_num(box[1:]), np.nan_to_num(truth[1:]), bound=(320, 240))
        ious = ious[visible[1:]]
        assert got["ao"] == pytest.approx(float(np.mean(ious)), abs=1e-3)
        assert got["sr"] == pytest.approx(float(np.mean(ious > 0.5)), abs=1e-3)
        assert 0.3 < got["ao"] <= 1.0, "csrt and kcf hold this target"
        if SUMMARY_HAS_FIELD_SCORES:
            for key in ("ao", "sr"):
                assert got[key] == pytest.approx(
                    summary.loc[tracker, SUMMARY_COLUMNS[key]], abs=1e-3
                )


def test_otb_report_on_rovlock_results(dataset: dict[str, Path], tmp_path: Path) -> None:
    """``ExperimentOTB.report`` as it is; only its constructor is left out (it downloads
    OTB's own sequences): the attributes it sets are set the same way here."""
    out = dataset["replay-otb"]
    exp = ExperimentOTB.__new__(ExperimentOTB)
    exp.dataset = _otb(dataset["otb"])
    exp.result_dir = str(out / "results" / "OTB2015")
    exp.report_dir = str(tmp_path / "reports")
    exp.nbins_iou, exp.nbins_ce = 21, 51
    report = exp.report(["csrt", "kcf"])
    summary = pd.read_csv(out / "summary.csv").set_index("tracker")
    for tracker in ("csrt", "kcf"):
        got = report[tracker]["overall"]
        box, truth = _rovlock_boxes(dataset, "otb", tracker)
        ious, errs = rect_iou(box, truth), center_error(box, truth)
        succ = np.mean(np.greater(ious[:, None], np.linspace(0, 1, 21)[None, :]), axis=0)
        prec = np.mean(np.less_equal(errs[:, None], np.arange(51)[None, :]), axis=0)
        assert got["success_score"] == pytest.approx(float(np.mean(succ)), abs=1e-3)
        assert got["precision_score"] == pytest.approx(float(prec[20]), abs=1e-3)
        assert got["success_score"] > 0.3
        if SUMMARY_HAS_FIELD_SCORES:
            n = int(summary.loc[tracker, "score_frames"])
            assert n == len(box) - 1, "every frame visible: OTB scores them all too"
            for key, first in (("success_score", 20 / 21), ("precision_score", 1.0)):
                want = otb_with_first_frame(summary.loc[tracker, SUMMARY_COLUMNS[key]], n, first)
                assert got[key] == pytest.approx(want, abs=1e-3)
