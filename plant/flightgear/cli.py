"""The FlightGear flags, shared by ruav-plant, ruav-sim (which passes them on to the plant) and ruav-replay."""

from __future__ import annotations

import argparse

from plant.flightgear.multiplayer import check_model_path
from plant.flightgear.sender import DEFAULT_MODEL_PATH, DEFAULT_RATE_HZ, Endpoint, FlightGearConfig, parse_endpoint


def _endpoint(text: str) -> Endpoint:
    try:
        return parse_endpoint(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _rate(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a number of Hz") from None
    if not 0.0 < value <= 1000.0:
        raise argparse.ArgumentTypeError(f"{text!r}: the rate must be in (0, 1000] Hz")
    return value


def _model(text: str) -> str:
    try:
        return check_model_path(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_flightgear_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("FlightGear output (docs/flightgear.md)")
    g.add_argument("--flightgear", type=_endpoint, metavar="HOST:PORT",
                   help="send FGNetFDM v24 packets, vehicle i to PORT + i - 1 (fgfs --fdm=null --native-fdm=...)")
    g.add_argument("--flightgear-multiplayer", type=_endpoint, metavar="HOST:PORT",
                   help="send every vehicle as a multiplayer aircraft to one FlightGear (fgfs --multiplay=in,...)")
    g.add_argument("--flightgear-rate-hz", type=_rate, default=DEFAULT_RATE_HZ,
                   help=f"packets per second per vehicle, wall clock (default {DEFAULT_RATE_HZ:g})")
    g.add_argument("--flightgear-model", type=_model, default=DEFAULT_MODEL_PATH, metavar="PATH",
                   help=f"multiplayer model path under FG_ROOT (default {DEFAULT_MODEL_PATH})")


def flightgear_config(args: argparse.Namespace) -> FlightGearConfig | None:
    """The output the flags ask for, None without --flightgear or --flightgear-multiplayer."""
    if args.flightgear is None and args.flightgear_multiplayer is None:
        return None
    return FlightGearConfig(native=args.flightgear, multiplayer=args.flightgear_multiplayer,
                            rate_hz=args.flightgear_rate_hz, model_path=args.flightgear_model)  # fmt: skip


def flightgear_argv(config: FlightGearConfig | None) -> list[str]:
    """The same flags again, for a child process."""
    if config is None:
        return []
    argv = []
    if config.native is not None:
        argv += ["--flightgear", str(config.native)]
    if config.multiplayer is not None:
        argv += ["--flightgear-multiplayer", str(config.multiplayer)]
    return argv + ["--flightgear-rate-hz", repr(config.rate_hz), "--flightgear-model", config.model_path]
