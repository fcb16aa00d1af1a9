"""Build, on a machine without a GPU, the CUDA kernel cache that a device machine's training would otherwise compile.

A fresh device machine spends 100 .. 200 s of its 30-minute budget compiling Warp kernels before the first training
step (TRAINING.md). NVRTC ships inside warp-lang and needs no GPU, so this script runs one tiny CPU iteration of
`consjump train high` and `consjump train low` (which loads every Warp module training uses, MuJoCo Warp's included),
then compiles each loaded module for the given CUDA architecture into Warp's kernel cache, with the hash a CUDA load
computes. `warp_cache.sh restore DIR` on the device machine unpacks the result; a module whose hash differs there (a
device-dependent kernel) simply compiles as before.

usage: WARP_CACHE_PATH=/tmp/aot python benchmarks/warp_aot_cache.py OUT_DIR [--arch 90] [--low CHECKPOINT]
writes OUT_DIR/warp_cache.tgz.part-* (`warp_cache.sh save`'s parts), holding only the CUDA binaries and their
metadata."""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import warp as wp

from consjump.cli import main as consjump_main

REPO = Path(__file__).resolve().parents[1]


def load_training_modules(low_checkpoint: str, log_root: str) -> list:
    """The Warp modules one CPU iteration of each trainer loads."""
    common = ["--device", "cpu", "--num-envs", "8", "--max-iterations", "1"]
    consjump_main(["train", "high", *common, "--low", low_checkpoint, "--log-root", f"{log_root}/high"])
    consjump_main(["train", "low", *common, "--log-root", f"{log_root}/low"])
    from warp._src.context import user_modules  # private: Warp lists the modules it has built nowhere else

    return [module for module in user_modules.values() if module.execs]


def with_metadata(binaries: list[Path]) -> list[Path]:
    """The compiled binaries and the metadata file a load reads beside each (not the CPU objects or the sources)."""
    files = []
    for binary in binaries:
        files.append(binary)
        files.extend(sorted(binary.parent.glob("*.meta")))
    return files


def pack(files: list[Path], root: Path, out_dir: Path) -> list[Path]:
    """Copy `files` (paths relative to root kept) into a scratch cache folder and pack it with `warp_cache.sh save`,
    so the parts have the one format `warp_cache.sh restore` reads."""
    with tempfile.TemporaryDirectory() as scratch:
        for f in files:
            dest = Path(scratch) / f.relative_to(root)
            dest.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(f, dest)
        subprocess.run(["bash", str(REPO / "benchmarks/warp_cache.sh"), "save", str(out_dir)],
                       env={**os.environ, "WARP_CACHE_PATH": scratch}, check=True)
    return sorted(out_dir.glob("warp_cache.tgz.part-*"))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out_dir", type=Path)
    p.add_argument("--arch", type=int, default=90, help="CUDA compute capability (90: H100 and H200)")
    p.add_argument("--low", default=str(REPO / "checkpoints/low/policy.pt"), help="low level for `train high`")
    args = p.parse_args()
    wp.init()
    cache_dir = Path(wp.config.kernel_cache_dir)
    with tempfile.TemporaryDirectory() as runs:
        modules = load_training_modules(args.low, runs)
    binaries = [path for module in modules for path in wp.compile_aot_module(module, arch=args.arch)]
    files = with_metadata(binaries)
    # the cache folder is <WARP_CACHE_PATH>/<warp version>: the parts keep the version folder, as a restore expects
    parts = pack(files, cache_dir.parent, args.out_dir)
    print(f"{len(modules)} modules compiled for sm_{args.arch}; {len(files)} files packed into "
          f"{len(parts)} part(s) under {args.out_dir} ({sum(p.stat().st_size for p in parts) / 2**20:.1f} MiB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
