"""``vinum detector``: train, evaluate and try the trunk segmenters.

    vinum detector train --coco DIR [--out CKPT] [--epochs N] [--resume CKPT] ...
    vinum detector eval --coco DIR --checkpoint CKPT
    vinum detector predict IMAGE --checkpoint CKPT -o overlay.png
    vinum detector predict IMAGE --segmenter red_balls -o overlay.png

Training shows a progress bar, writes the checkpoint periodically and at every epoch
end, and resumes from any checkpoint it wrote. Evaluation prints COCO AP and AP50
for boxes and masks. Prediction draws masks, boxes and scores over the image.
torch is imported only by the commands that need it.
"""

from __future__ import annotations

import argparse
import json
import shutil
import signal
import sys
from pathlib import Path

from vinum_bt.cli.argtypes import SEED, number, positive
from vinum_bt.errors import Position, VinumError

__all__ = ["register"]


def _add_network_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--device", default="auto", help="auto (CUDA when available), cpu, cuda or cuda:N (default: auto)")
    parser.add_argument("--min-size", type=positive(int), default=None, help="shorter image side the network sees (default: the checkpoint's; training: 480, preset sim 320)")
    parser.add_argument("--max-size", type=positive(int), default=None, help="longer-side cap (default: the checkpoint's; training: 640)")


SIM_SCENARIOS = ("default_row", "curved_row", "false_positives", "missing_vines", "two_rows")
"""The shipped trunk scenarios the ``sim`` preset's randomised data is built around
(``fog`` is left out: fog is a held-out condition)."""
SIM_TRAIN_IMAGES = 3000
"""Training images of the ``sim`` dataset: the 60-minute budget sees each about three
times (800 images were seen 12 times each)."""


def _sim_dataset(quiet: bool) -> Path:
    """The ``sim`` preset's randomised dataset in the cache, exported on first use."""
    from vinum_bt.perception.maskrcnn import cache_dir
    from vinum_bt.robot.sim.dataset import DATASET_VERSION, randomised_splits

    folder = cache_dir() / "datasets" / "sim"
    annotations = folder / "train" / "annotations.json"
    if not annotations.is_file() or _dataset_version(annotations) != DATASET_VERSION:
        print(f"exporting the randomised simulator dataset to {folder} (once per dataset version)")
        if folder.is_dir():
            shutil.rmtree(folder)
        randomised_splits(folder, SIM_SCENARIOS, ("hyqreal", "aliengo"), SIM_TRAIN_IMAGES, valid=60, held_out=40, seed=0, progress=not quiet)
    return folder


def _dataset_version(annotations: Path) -> str:
    """The ``info.version`` of an exported dataset ("" when unreadable)."""
    try:
        return str(json.loads(annotations.read_text()).get("info", {}).get("version", ""))
    except (OSError, ValueError):
        return ""


def _train(args: argparse.Namespace) -> int:
    import dataclasses

    import torch

    from vinum_bt.perception.maskrcnn import cached_model
    from vinum_bt.perception.train import PRESETS, Stopped, TrainSettings, train

    if args.threads:
        torch.set_num_threads(args.threads)
    base = PRESETS[args.preset] if args.preset else TrainSettings()
    given = {
        "variant": args.variant,
        "epochs": args.epochs,
        "batch_size": args.batch_size,
        "lr": args.lr,
        "min_size": args.min_size,
        "max_size": args.max_size,
        "checkpoint_every": args.checkpoint_every,
        "rois_per_image": args.rois_per_image,
        "max_iterations": args.max_iterations,
        "schedule": args.schedule,
        "warmup": args.warmup,
        "normalise": args.normalise,
        "light_jitter": args.light_jitter,
        "budget_s": args.budget_min * 60.0 if args.budget_min is not None else None,
    }
    settings = dataclasses.replace(base, device=args.device, seed=args.seed, flip=not args.no_flip, **{k: v for k, v in given.items() if v is not None})
    coco = args.coco
    export = Path(args.export) if args.export else None
    if args.preset:
        coco = coco or [_sim_dataset(args.quiet)]
        default_out = cached_model(args.preset).with_name(f"{args.preset}.train.pt")
        export = export or cached_model(args.preset)
    else:
        if not coco:
            raise VinumError("train needs --coco DIR (or --preset sim)", hint="e.g. vinum detector train --preset sim, or --coco out/sim_train")
        default_out = Path("out") / "detector" / f"{settings.variant}.pt"
    out = Path(args.out) if args.out else Path(args.resume) if args.resume else default_out
    resume = args.resume
    if resume is None and args.preset and out.is_file() and not args.restart:
        resume = out  # a preset run continues its own checkpoint
    previous = signal.signal(signal.SIGTERM, _interrupt)  # a kill saves like Ctrl-C
    try:
        result = train(coco, out, settings, resume=resume, progress=not args.quiet, export=export)
    finally:
        signal.signal(signal.SIGTERM, previous)
    if result.losses:
        print(
            f"trained {len(result.losses)} iterations (total {result.iteration}, epoch {result.epoch}/{settings.epochs}, {result.seconds / 60:.1f} min); loss {result.losses[0]:.3f} -> {result.losses[-1]:.3f}; stopped: {result.stopped.value}"
        )
    else:
        spent = (
            f"its {settings.budget_s / 60:.0f} min budget is spent ({result.seconds / 60:.0f} min trained); give a larger --budget-min"
            if result.stopped is Stopped.BUDGET
            else f"it has reached epoch {result.epoch}/{settings.epochs}; give more --epochs"
        )
        afresh = "start afresh with --restart" if args.preset else "train a new checkpoint (no --resume)"
        print(f"nothing to do: {spent}, or {afresh}")
    print(f"checkpoint: {result.checkpoint}\nloss curve: {result.checkpoint}.loss.png")
    if export is not None:
        print(f"weights-only model: {export}")
    if result.stopped is Stopped.INTERRUPTED:
        print(f"interrupted: saved at iteration {result.iteration}; continue with --resume {result.checkpoint}", file=sys.stderr)
        return 130
    return 0


def _interrupt(*_: object) -> None:
    raise KeyboardInterrupt


def _export(args: argparse.Namespace) -> int:
    from vinum_bt.perception.maskrcnn import export_weights

    out = export_weights(args.checkpoint, args.out)
    print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB, weights only)")
    return 0


def _maskrcnn_options(args: argparse.Namespace) -> dict:
    options = {"checkpoint": args.checkpoint, "device": args.device}
    for name in ("min_size", "max_size", "score_threshold"):
        value = getattr(args, name, None)
        if value is not None:
            options[name] = value
    return options


def _maskrcnn_config(args: argparse.Namespace):
    from vinum_bt.perception.config import MaskRCNNConfig, load_perception_config, override

    problems: list = []
    base = load_perception_config(args.perception_config).segmenters.get("maskrcnn", MaskRCNNConfig())
    config = override(base, _maskrcnn_options(args), Position("command line"), problems)
    if problems:
        raise VinumError(problems)
    return config


def _eval(args: argparse.Namespace) -> int:
    import torch

    from vinum_bt.perception.config import load_perception_config
    from vinum_bt.perception.evaluate import evaluate_conditions, evaluation_segmenter, plot_conditions
    from vinum_bt.perception.pipeline import make_segmenter

    if args.threads:
        torch.set_num_threads(args.threads)
    perception = load_perception_config(args.perception_config)
    segmenters = [evaluation_segmenter(_maskrcnn_config(args))]
    segmenters += [make_segmenter(name, perception) for name in (args.compare or ["bark_robust"]) if name != "none"]
    table = evaluate_conditions(args.coco, segmenters, progress=not args.quiet)
    print(f"{'condition':16}{'segmenter':14}{'mask AP':>9}{'AP50':>7}{'small':>7}{'larger':>7}{'box AP':>9}{'AP50':>7}")
    for condition, row in table.items():
        for name, scores in row.items():
            mask, box = scores["segm"], scores["bbox"]
            sizes = "".join(f"{mask[f'AP50_{size}']:7.3f}" for size in ("small", "larger"))
            print(f"{condition:16}{name:14}{mask['AP']:9.3f}{mask['AP50']:7.3f}{sizes}{box['AP']:9.3f}{box['AP50']:7.3f}")
    print("small / larger: mask AP50 of the trunks under / at least 32 x 32 pixels (COCO's small objects: far or mostly hidden)")
    if args.json:
        Path(args.json).write_text(json.dumps(table, indent=2))
    if args.plot:
        plot_conditions(table, args.plot)
        print(f"plot: {args.plot}")
    return 0


def _predict(args: argparse.Namespace) -> int:
    import cv2

    from vinum_bt.perception.config import load_perception_config
    from vinum_bt.perception.imagefile import read_rgb
    from vinum_bt.perception.overlay import draw_instances
    from vinum_bt.perception.pipeline import make_segmenter

    rgb = read_rgb(args.image)
    name = args.segmenter or ("maskrcnn" if args.checkpoint else None)
    if name is None:
        raise VinumError("predict needs --checkpoint CKPT (Mask R-CNN) or --segmenter NAME", hint="e.g. --segmenter red_balls")
    config = load_perception_config(args.perception_config)
    segmenter = make_segmenter(name, config, **(_maskrcnn_options(args) if args.checkpoint else {}))
    instances = segmenter.segment(rgb)
    out = Path(args.output) if args.output else Path(Path(args.image).stem + "_overlay.png")
    if not cv2.imwrite(str(out), cv2.cvtColor(draw_instances(rgb, instances), cv2.COLOR_RGB2BGR)):
        raise VinumError(f"cannot write {out}", where=Position(str(out)), hint="check the folder exists and is writable")
    for inst in instances:
        x0, y0, x1, y1 = inst.box
        print(f"{inst.label:8} score {inst.score:.2f}  box [{x0:.0f}, {y0:.0f}, {x1:.0f}, {y1:.0f}]  area {inst.area} px")
    print(f"{len(instances)} instance(s); overlay: {out}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``vinum detector train|eval|predict``."""
    from vinum_bt.perception.config import NORMALISATIONS, VARIANTS

    parser = subparsers.add_parser("detector", help="train, evaluate and try the trunk segmenters", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="detector_command", metavar="SUBCOMMAND", parser_class=type(parser))

    train = sub.add_parser("train", help="train a Mask R-CNN on COCO instance data (resumable)")
    train.add_argument(
        "--preset",
        choices=("sim",),
        help="a measured recipe: sim = the randomised simulator data (exported to the cache on first use), mobilenet_v3_lite, a 60 min budget, written to the cache where `segmenter: maskrcnn` finds it",
    )
    train.add_argument("--coco", action="append", help="COCO dataset folder (or its annotation file); a train/ split is used when present; repeat to train on several")
    train.add_argument("--out", help="checkpoint to write (default: out/detector/VARIANT.pt, the --resume file, or with --preset the cache's PRESET.train.pt)")
    train.add_argument("--export", help="also write a weights-only copy here at every save (with --preset: the cache's PRESET.pt)")
    train.add_argument("--resume", help="continue from this checkpoint (its variant, optimiser and progress); a --preset run continues its own")
    train.add_argument("--restart", action="store_true", help="with --preset: start afresh instead of continuing the cached checkpoint")
    train.add_argument("--variant", choices=VARIANTS, default=None, help="network (default: mobilenet_v3; preset sim: mobilenet_v3_lite)")
    train.add_argument("--epochs", type=positive(int), default=None, help="total epochs to reach (default: 20)")
    train.add_argument("--budget-min", type=positive(float), default=None, help="total wall-clock minutes of training; saves and stops when spent (preset sim: 60)")
    train.add_argument("--batch-size", type=positive(int), default=None, help="images per step (default 2)")
    train.add_argument("--lr", type=positive(float), default=None, help="AdamW learning rate (default: 3e-4; preset sim: 1e-3)")
    train.add_argument(
        "--schedule",
        choices=("constant", "cosine"),
        default=None,
        help="learning rate after the warm-up: constant, or cosine over the epochs or the budget (default constant; preset sim: cosine)",
    )
    train.add_argument("--warmup", type=number(int, low=0, high=10**9), default=None, help="iterations of linear learning-rate warm-up (default 0; preset sim: 50)")
    train.add_argument("--checkpoint-every", type=number(int, low=0, high=10**9), default=None, help="also save every N iterations (0: only at epoch ends; default 200)")
    train.add_argument("--rois-per-image", type=positive(int), default=None, help="proposals per image the heads learn from (default 512; preset sim: 64)")
    train.add_argument("--max-iterations", type=number(int, low=0, high=10**9), default=None, help="stop this call after N iterations (0: run to --epochs)")
    train.add_argument("--seed", type=SEED, default=0)
    train.add_argument("--no-flip", action="store_true", help="no random horizontal flips")
    train.add_argument(
        "--normalise",
        choices=NORMALISATIONS,
        default=None,
        help="input normalisation: imagenet (fixed mean/std) or per_image (each image to zero mean, unit std: dim and foggy frames look like clear ones); default imagenet, preset sim: per_image",
    )
    train.add_argument(
        "--light-jitter",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="random exposure, gamma and white balance per training image (default off; preset sim: on)",
    )
    _add_network_options(train)
    train.set_defaults(func=_train)

    export = sub.add_parser("export", help="write the weights-only copy of a training checkpoint (what a mission loads)")
    export.add_argument("checkpoint", help="a checkpoint written by `vinum detector train`")
    export.add_argument("out", help="the weights-only file to write")
    export.set_defaults(func=_export)

    evaluate = sub.add_parser("eval", help="COCO AP and AP50 (mask, box) of a checkpoint and the colour segmenter, per held-out condition")
    evaluate.add_argument(
        "--coco", required=True, help="COCO dataset folder: an export with valid/ and heldout/NAME/ (one row each), or one dataset (valid/, val/ or test/ split when present)"
    )
    evaluate.add_argument("--checkpoint", default="", help="Mask R-CNN checkpoint (default: the cached model of `vinum detector train --preset sim`)")
    evaluate.add_argument(
        "--compare", action="append", metavar="SEGMENTER", help="configured segmenter scored on the same images (repeatable; default bark_robust; --compare none for none)"
    )
    evaluate.add_argument("--json", help="also write the scores to this JSON file")
    evaluate.add_argument("--plot", help="also draw mask AP50 per condition and segmenter to this PNG")
    _add_network_options(evaluate)
    evaluate.set_defaults(func=_eval)

    predict = sub.add_parser("predict", help="segment one image and write an overlay PNG")
    predict.add_argument("image")
    predict.add_argument("--checkpoint", help="a Mask R-CNN checkpoint")
    predict.add_argument("--segmenter", help="a configured segmenter instead (bark, red_balls, ...)")
    predict.add_argument("-o", "--output", help="overlay PNG to write (default: IMAGE_overlay.png here)")
    predict.add_argument("--score-threshold", type=number(float, low=0.0, high=1.0), default=None, help="Mask R-CNN: keep detections scoring at least this")
    _add_network_options(predict)
    predict.set_defaults(func=_predict)

    for command in (train, evaluate, predict):
        command.add_argument("--perception-config", default=None, help="perception settings file (default: config/perception.yaml)")
        command.add_argument("--threads", type=positive(int), default=None, help="torch CPU threads")
        command.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=lambda args: parser.print_help() or 2)
