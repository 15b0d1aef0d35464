"""Data files a user hands vinum: trial logs, COCO datasets, images. Each malformed one
is one clear line (exit 2), never a traceback, a hang or an out-of-memory crash."""

from __future__ import annotations

import json
import struct
import time
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest

from vinum_bt.cli import main
from vinum_bt.errors import VinumError
from vinum_bt.perception.coco import CocoInstances
from vinum_bt.perception.imagefile import header_size, read_rgb
from vinum_bt.runner.log import LOG_FORMAT, LOG_VERSION


def _refused(argv: list[str], capsys) -> str:
    started = time.monotonic()
    assert main(argv) == 2
    assert time.monotonic() - started < 20
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.mark.parametrize("command", [["report"], ["replay", "--view", "tui", "--speed", "0"]])
def test_a_binary_file_is_not_a_trial_log(command: list[str], tmp_path: Path, capsys) -> None:
    log = tmp_path / "trial.jsonl"
    log.write_bytes(bytes(range(256)) * 20)
    line = _refused([*command, str(log)], capsys)
    assert line.startswith(f"{log}:1:1: error:") and "not UTF-8 text" in line


def test_a_50_mb_line_is_refused_at_once(tmp_path: Path, capsys) -> None:
    log = tmp_path / "trial.jsonl"
    header = {"kind": "header", "format": LOG_FORMAT, "format_version": LOG_VERSION}
    log.write_text(json.dumps(header) + "\n" + '{"kind": "tick", "x": "' + "a" * 50_000_000 + '"}\n')
    line = _refused(["replay", str(log), "--view", "tui", "--speed", "0"], capsys)
    assert line.startswith(f"{log}:2:1: error: line longer than")


def _png_claiming(width: int, height: int) -> bytes:
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + chunk(b"IEND", b"")


def test_an_image_claiming_60000_pixels_a_side_is_refused_before_decoding(tmp_path: Path, capsys) -> None:
    image = tmp_path / "huge.png"
    image.write_bytes(_png_claiming(60000, 60000))
    assert header_size(image.read_bytes()) == (60000, 60000)
    line = _refused(["detector", "predict", str(image), "--segmenter", "bark", "-o", str(tmp_path / "o.png")], capsys)
    assert "claims 60000 x 60000 pixels" in line


def test_a_real_image_reads_and_its_header_size_is_right(tmp_path: Path) -> None:
    for name in ("a.png", "a.jpg"):
        cv2.imwrite(str(tmp_path / name), np.full((30, 50, 3), 90, np.uint8))
        assert header_size((tmp_path / name).read_bytes()) == (50, 30)
        assert read_rgb(tmp_path / name).shape == (30, 50, 3)


def _dataset(folder: Path, annotations: list[dict]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(folder / "a.png"), np.full((40, 60, 3), 90, np.uint8))
    data = {"images": [{"id": 7, "file_name": "a.png", "width": 60, "height": 40}], "categories": [{"id": 1, "name": "trunk"}], "annotations": annotations}
    (folder / "annotations.json").write_text(json.dumps(data))
    return folder


GOOD = {"id": 1, "image_id": 7, "category_id": 1, "segmentation": [[10, 5, 20, 5, 20, 35, 10, 35]], "bbox": [10, 5, 10, 30], "area": 300, "iscrowd": 0}


@pytest.mark.parametrize(
    "change, needle",
    [
        ({"bbox": [10, 5, -10, 30]}, "bbox must be"),
        ({"category_id": 5}, "category 5, which is not in 'categories'"),
        ({"image_id": 99}, "names image 99, which is not in 'images'"),
        ({"segmentation": {"size": [40, 60], "counts": "\u00ff garbage \u2603"}}, "compressed RLE counts must be"),
        ({"segmentation": {"size": [40, 60], "counts": [5, 7]}}, "uncompressed RLE counts"),
        ({"segmentation": {"size": [400, 600], "counts": [240000]}}, "is not the image's"),
        ({"segmentation": [[1, 2, 3]]}, "each polygon must be"),
    ],
)
def test_a_malformed_coco_file_is_refused_before_training(change: dict, needle: str, tmp_path: Path) -> None:
    folder = _dataset(tmp_path / "data", [GOOD, {**GOOD, "id": 2, **change}])
    with pytest.raises(VinumError) as info:
        CocoInstances(folder)
    (diagnostic,) = info.value.diagnostics
    assert str(diagnostic.where) == str(folder / "annotations.json")
    assert "annotations[1] (id 2)" in diagnostic.message and needle in diagnostic.message


def test_a_sound_coco_file_still_reads(tmp_path: Path) -> None:
    from pycocotools import mask as mask_utils

    rle = mask_utils.encode(np.asfortranarray(np.pad(np.ones((10, 10), np.uint8), ((5, 25), (10, 40)))))
    compressed = {**GOOD, "id": 2, "segmentation": {"size": [40, 60], "counts": rle["counts"].decode()}}
    dataset = CocoInstances(_dataset(tmp_path / "data", [GOOD, compressed]))
    assert len(dataset[0].labels) == 2
