"""The `bench` command line: one module per area, each exposing `register(subparsers)`."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from bench import (
    cli_can,
    cli_gyro,
    cli_plant,
    cli_ratetable,
    cli_run,
    cli_selfcheck,
    cli_service,
    dut,
)
from bench.errors import CliError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="bench",
        description="losbench: HIL bench for LOS-stabilized gimbal controller boards",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    cli_gyro.register(sub)
    cli_can.register(sub)
    cli_plant.register(sub)
    dut.register(sub)
    cli_service.register(sub)
    cli_ratetable.register(sub)
    cli_run.register(sub)
    cli_selfcheck.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except CliError as exc:
        print(f"bench: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0
    except KeyboardInterrupt:
        print("bench: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
