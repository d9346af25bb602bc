"""``bumptool cache info|clear``: the derived-normals cache."""

from __future__ import annotations

from typing import Annotated

import typer

from bumptool.cli.output import echo_data

cache_app = typer.Typer(
    help="The derived-normals cache (normal maps baked from height maps): its size, or clear it.",
    no_args_is_help=True,
)


@cache_app.command("info")
def cache_info(
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Show the cache folder, its entries, their size and the cap (BUMPTOOL_CACHE_MAX_MB)."""
    from bumptool.render import cache

    data = cache.info()
    echo_data(data, as_json, lambda: [
        f"path: {data['path']}",
        f"entries: {data['entries']}",
        f"size: {data['bytes'] / 2**20:.1f} MB ({data['bytes']} bytes)",
        f"cap: {data['cap_bytes'] / 2**20:.1f} MB (least recently used entries are removed above it; {cache.CAP_ENV} sets it)",
    ])


@cache_app.command("clear")
def cache_clear(
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Remove every derived normal map from the cache (they are rebuilt when needed)."""
    from bumptool.render import cache

    data = cache.clear()
    echo_data(data, as_json, lambda: f"removed {data['removed']} entries ({data['bytes']} bytes) from {data['path']}")
