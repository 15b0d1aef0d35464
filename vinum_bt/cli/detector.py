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
from pathlib import Path

from vinum_bt.cli.argtypes import SEED, number, positive
from vinum_bt.errors import Position, VinumError

__all__ = ["register"]


def _add_network_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--device", default="auto", help="auto (CUDA when available), cpu, cuda or cuda:N (default: auto)")
    parser.add_argument("--min-size", type=positive(int), default=None, help="shorter image side the network sees (default: the checkpoint's; training: 480)")
    parser.add_argument("--max-size", type=positive(int), default=None, help="longer-side cap (default: the checkpoint's; training: 640)")


def _train(args: argparse.Namespace) -> int:
    import torch

    from vinum_bt.perception.train import TrainSettings, train

    if args.threads:
        torch.set_num_threads(args.threads)
    out = Path(args.out) if args.out else Path(args.resume) if args.resume else Path("out") / "detector" / f"{args.variant}.pt"
    settings = TrainSettings(
        variant=args.variant,
        epochs=args.epochs,
        batch_size=args.batch_size,
        lr=args.lr,
        min_size=args.min_size or 480,
        max_size=args.max_size or 640,
        device=args.device,
        checkpoint_every=args.checkpoint_every,
        rois_per_image=args.rois_per_image,
        flip=not args.no_flip,
        seed=args.seed,
        max_iterations=args.max_iterations,
    )
    result = train(args.coco, out, settings, resume=args.resume, progress=not args.quiet)
    if result.losses:
        print(f"trained {len(result.losses)} iterations (total {result.iteration}, epoch {result.epoch}/{args.epochs}); loss {result.losses[0]:.3f} -> {result.losses[-1]:.3f}")
    else:
        print(f"nothing to do: the checkpoint has already reached epoch {result.epoch}/{args.epochs}")
    print(f"checkpoint: {result.checkpoint}\nloss curve: {result.checkpoint}.loss.png")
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

    from vinum_bt.perception.evaluate import evaluate

    if args.threads:
        torch.set_num_threads(args.threads)
    scores = evaluate(args.coco, _maskrcnn_config(args), progress=not args.quiet)
    print(f"{'':6}{'AP':>8}{'AP50':>8}")
    for kind, values in scores.items():
        print(f"{kind:6}{values['AP']:8.3f}{values['AP50']:8.3f}")
    if args.json:
        Path(args.json).write_text(json.dumps(scores, indent=2))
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
    from vinum_bt.perception.config import VARIANTS

    parser = subparsers.add_parser("detector", help="train, evaluate and try the trunk segmenters", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="detector_command", metavar="SUBCOMMAND", parser_class=type(parser))

    train = sub.add_parser("train", help="train a Mask R-CNN on COCO instance data (resumable)")
    train.add_argument("--coco", required=True, help="COCO dataset folder (or its annotation file); a train/ split is used when present")
    train.add_argument("--out", help="checkpoint to write (default: out/detector/VARIANT.pt, or the --resume file)")
    train.add_argument("--resume", help="continue from this checkpoint (its variant, optimiser and progress)")
    train.add_argument("--variant", choices=VARIANTS, default="mobilenet_v3", help="network (default: mobilenet_v3)")
    train.add_argument("--epochs", type=positive(int), default=20, help="total epochs to reach (default: 20)")
    train.add_argument("--batch-size", type=positive(int), default=2)
    train.add_argument("--lr", type=positive(float), default=3e-4, help="AdamW learning rate (default: 3e-4)")
    train.add_argument("--checkpoint-every", type=number(int, low=0, high=10**9), default=200, help="also save every N iterations (0: only at epoch ends; default 200)")
    train.add_argument("--rois-per-image", type=positive(int), default=512, help="proposals per image the heads learn from (default 512; 64-128 is far faster on a CPU)")
    train.add_argument("--max-iterations", type=number(int, low=0, high=10**9), default=0, help="stop this call after N iterations (0: run to --epochs)")
    train.add_argument("--seed", type=SEED, default=0)
    train.add_argument("--no-flip", action="store_true", help="no random horizontal flips")
    _add_network_options(train)
    train.set_defaults(func=_train)

    evaluate = sub.add_parser("eval", help="COCO AP and AP50 of a checkpoint on a COCO dataset")
    evaluate.add_argument("--coco", required=True, help="COCO dataset folder (valid/, val/ or test/ split when present)")
    evaluate.add_argument("--checkpoint", required=True)
    evaluate.add_argument("--json", help="also write the scores to this JSON file")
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
