"""The plugin commands: ``bumptool plugins`` (list them, or ``--check`` every technique) and
``bumptool new-technique`` (write a plugin distribution to start from)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from bumptool.cli.options import PluginOption, TemplateName, use_plugins
from bumptool.cli.output import notice, table_console
from bumptool.errors import BumptoolError

plugins_app = typer.Typer()

PLUGINS_HELP = """List the technique plugins: distribution, version, the techniques each registered, status, warnings and errors.

--check [NAME...] also compiles and links every technique's program (or only those of the techniques or plugins NAMEd), renders one frame of the default scene with each, warns about parameters whose uniform is not active in the linked program, and exits 2 when anything failed. --json then prints one object: ok, techniques (one result each), plugins.
"""


@plugins_app.command("plugins", help=PLUGINS_HELP)
def plugins_command(
    names: Annotated[
        list[str] | None,
        typer.Argument(metavar="NAME", help="With --check: the techniques or plugins to check (default: all).", show_default=False),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print a JSON list, one object per plugin.")] = False,
    compile_shaders: Annotated[
        bool,
        typer.Option(
            "--compile/--no-compile",
            help="Also compile every technique's shaders on a headless context (shader errors show as failures).",
        ),
    ] = True,
    check: Annotated[
        bool, typer.Option("--check", help="Validate, compile, link and render one frame per technique; exit 2 on any failure.")
    ] = False,
    plugin: PluginOption = None,
) -> None:
    from bumptool.render import commands

    use_plugins(plugin)
    if names and not check:
        raise typer.BadParameter("NAMEs are for --check", param_hint="NAME")
    if check:
        _plugins_check(names or [], as_json)
        return
    records, notices = commands.plugin_report(compile_shaders)
    for message in notices:
        notice(message)
    if as_json:
        typer.echo(json.dumps(records))
        return
    _print_plugin_table(records)


def _print_plugin_table(records: list[dict]) -> None:
    from rich.table import Table

    table = Table()
    for heading in ("plugin", "distribution", "version", "techniques", "status"):
        table.add_column(heading)
    for record in records:
        status = record["status"] + (f" ({record['disabled_by']})" if record.get("disabled_by") else "")
        table.add_row(
            record["name"], record["distribution"] or "-", record["version"] or "-",
            ", ".join(record["techniques"]) or "-", status,
        )
    console = table_console()
    console.print(table)
    for record in records:
        for warning in record.get("warnings", []):
            console.print(f"{record['name']}: warning: {warning}", markup=False, highlight=False)
        for error in record["errors"]:
            where = f" at {error['location']}" if error.get("location") else ""
            what = f" (technique {error['technique']})" if error.get("technique") else ""
            console.print(f"{record['name']}{what}: {error['phase']} failed{where}: {error['message']}", markup=False, highlight=False)


def _plugins_check(names: list[str], as_json: bool) -> None:
    from bumptool.render import headless
    from bumptool.render.check import check_techniques
    from bumptool.render.registry import default_registry
    from bumptool.render.renderer import make_renderer

    registry = default_registry()
    ctx = headless.create_context()
    renderer = make_renderer(ctx, registry)
    try:
        results = check_techniques(renderer, names)
    finally:
        renderer.release()
        ctx.release()
    failed = [r for r in results if not r.ok]
    if as_json:
        typer.echo(json.dumps({"ok": not failed, "techniques": [r.to_dict() for r in results], "plugins": registry.to_list()}))
    else:
        for result in results:
            head = "ok  " if result.ok else "FAIL"
            detail = f"{result.primitives} primitives" if result.ok else f"{result.phase}: {result.error}"
            typer.echo(f"{head} {result.name} ({result.plugin or 'no plugin'}): {detail}")
            for warning in result.warnings:
                typer.echo(f"     warning: {warning}")
    if failed:
        raise BumptoolError(
            f"plugins --check: {len(failed)} of {len(results)} failed: " + ", ".join(r.name for r in failed)
        )


@plugins_app.command("new-technique")
def new_technique_command(
    name: Annotated[
        str,
        typer.Argument(metavar="NAME", help="Technique name (lowercase letters, digits and _, starting with a letter): also the entry point and the package name's tail.", show_default=False),
    ],
    directory: Annotated[
        Path | None, typer.Option("--dir", help="Folder to create the distribution in (default: ./bumptool-NAME).", show_default=False)
    ] = None,
    template: Annotated[
        TemplateName, typer.Option("--from", help="Start from: basic (Blinn-Phong), normal (normal mapping) or parallax (parallax occlusion mapping).")
    ] = TemplateName.basic,
    force: Annotated[bool, typer.Option("--force", help="Write into an existing non-empty folder.")] = False,
) -> None:
    """Write a complete plugin distribution: pyproject (entry point, package-data), module, shaders, a test, a README."""
    from bumptool.scaffold import new_technique

    target = directory if directory is not None else Path(f"bumptool-{name.replace('_', '-')}")
    files = new_technique(name, target, template=template.value, force=force)
    typer.echo(f"wrote {target} ({len(files)} files); try: bumptool render --plugin {files['package']} --technique {name} --out {name}.png")
