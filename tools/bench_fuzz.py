"""Fuzz an FCC's links at length (tools/mavfuzz.py) and print messages/s, crashes, hangs and state changes.

    python tools/bench_fuzz.py [--frames 1000000] [--port gcs|hil|both] [--signing on|off|both] [--seed 1]
                               [--batch 20000]

Each run starts a fresh ruav-fcc (and, for the GCS port, a ruav-plant); after each batch the FCC is asked for
its mode, arming, mission, fence and every parameter through the gcs library (docs/reliability.md).
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent


def load_mavfuzz():
    spec = importlib.util.spec_from_file_location("mavfuzz", HERE / "mavfuzz.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["mavfuzz"] = mod
    spec.loader.exec_module(mod)
    return mod


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=1_000_000, help="per port and mode (default 10^6)")
    p.add_argument("--port", choices=["gcs", "hil", "both"], default="both")
    p.add_argument("--signing", choices=["on", "off", "both"], default="both")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--batch", type=int, default=20_000, help="frames between state checks")
    p.add_argument("--verbose", action="store_true", help="a line per batch")
    args = p.parse_args(argv)
    mavfuzz = load_mavfuzz()
    ports = ["gcs", "hil"] if args.port == "both" else [args.port]
    modes = [True, False] if args.signing == "both" else [args.signing == "on"]
    failed = False
    for port in ports:
        for signing in modes:
            with tempfile.TemporaryDirectory() as tmp:
                r = mavfuzz.fuzz_campaign(port, args.frames, args.seed, Path(tmp), signing=signing,
                                          batch=args.batch, log=print if args.verbose else None)  # fmt: skip
            print(r.line() + (f", unanswered steps {r.steps_unanswered}" if port == "hil" else ""))
            print(f"  {r.fcc_summary}")
            for problem in r.problems[:5]:
                print(f"  problem: {problem}")
            failed |= bool(r.crashes or r.hangs)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
