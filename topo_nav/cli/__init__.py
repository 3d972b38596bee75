"""The ``topo-nav`` command line.

Each command lives in its own module of this package and registers itself on ``app``;
heavy imports (numba kernels, rclpy, zenoh, rerun) happen inside the commands, so
``topo-nav --help`` is instant. Errors a user can cause end as one line on stderr and
exit code 2, never a traceback.
"""

from __future__ import annotations

import importlib
import logging
import sys

import typer

app = typer.Typer(
    name="topo-nav",
    help="Topological navigation for ground robots with a 3D LiDAR.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

# Modules that register commands on ``app`` (one per command or command group).
COMMAND_MODULES = ("bench",)

for _name in COMMAND_MODULES:
    importlib.import_module(f"topo_nav.cli.{_name}")


def _user_errors() -> tuple[type[BaseException], ...]:
    from topo_nav.errors import TopoNavError
    from topo_nav.maps.errors import MapError
    from topo_nav.planners.errors import PlanningError

    return (TopoNavError, MapError, PlanningError)


def main(argv: list[str] | None = None) -> int:
    """Console-script entry point; returns the exit code."""
    import click

    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        result = app(args=argv, standalone_mode=False)
    except click.exceptions.Exit as exc:
        return int(exc.exit_code)
    except click.exceptions.Abort:
        print("topo-nav: aborted", file=sys.stderr)
        return 130
    except click.ClickException as exc:
        print(f"topo-nav: error: {exc.format_message()}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("topo-nav: interrupted", file=sys.stderr)
        return 130
    except _user_errors() as exc:
        print(f"topo-nav: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"topo-nav: error: {exc}", file=sys.stderr)
        return 2
    return int(result) if isinstance(result, int) else 0


if __name__ == "__main__":
    sys.exit(main())
