"""``clutch-judder materials``: list, show, validate and import friction-material files."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import typer

from clutch_judder.cli.common import EXIT_BAD_INPUT, handle_errors, table_text
from clutch_judder.errors import InputError
from clutch_judder.inputs.files import check_path

if TYPE_CHECKING:  # the material layer (numpy, scipy) is imported when a command runs
    from clutch_judder.materials.material import Material

app = typer.Typer(help="The friction-material database: list, show, validate, import.",
                  no_args_is_help=True)

DEFAULT_DATABASE = Path("materials")
PLOT_POINTS = 400

DatabaseOption = typer.Option(DEFAULT_DATABASE, "--database",
                              help="Directory of <id>.toml material files.")


def _summary_row(material: Material) -> list[str]:
    import numpy as np

    curve = material.curve()
    lo_m_s, hi_m_s = curve.v_min_m_s, curve.v_max_m_s
    steepest = float(np.min(curve.dmu_dv_at(np.linspace(lo_m_s, hi_m_s, PLOT_POINTS))))
    return [material.id, material.name, material.supplier,
            f"{curve.mean_gradient(lo_m_s, hi_m_s):+.4f}", f"{steepest:+.4f}",
            f"{lo_m_s:g}-{hi_m_s:g}"]


@app.command("list")
@handle_errors
def list_materials(database: Path = DatabaseOption) -> None:
    """List the materials: id, name, supplier, mean and steepest dmu/dv, slip-speed range."""
    from clutch_judder.materials.database import load_database

    materials = load_database(database)
    if not materials:
        typer.echo(f"no material files in {database}")
        return
    header = ["id", "name", "supplier", "mean dmu/dv [s/m]", "min dmu/dv [s/m]", "range [m/s]"]
    typer.echo(table_text(header, [_summary_row(m) for m in materials.values()]))


def _describe(material: Material) -> str:
    curve = material.curve()
    meta = [("id", material.id), ("name", material.name), ("supplier", material.supplier),
            ("grade", material.grade), ("revision", material.revision),
            ("source", material.source), ("test conditions", material.test_conditions),
            ("notes", material.notes), ("mu static", f"{curve.static_mu:g}"
                                        + ("" if material.mu_static is not None else
                                           " (mu at v = 0)")),
            ("file", str(material.path)), ("sha256", material.sha256)]
    if material.surface is not None:
        meta.insert(8, ("mu(v, T, p)", surface_text(material)))
    lines = [f"{key + ':':17}{value}" for key, value in meta]
    points = [[f"{v:g}", f"{mu:.4f}", f"{curve.dmu_dv_at(v):+.5f}"]
              for v, mu in zip(material.speed_m_s, material.mu)]
    return "\n".join(lines) + "\n\n" + table_text(
        ["slip speed [m/s]", "mu [-]", "dmu/dv [s/m]"], points)


def surface_text(material: Material, shown: bool = True) -> str:
    """One line on a mu(v, T, p) table: its axes (and which node the table below shows)."""
    law = material.surface
    parts = [f"v {law.speed_m_s[0]:g}-{law.speed_m_s[-1]:g} m/s ({len(law.speed_m_s)})"]
    node = []
    if law.temperature_c:
        parts.append(f"T {law.temperature_c[0]:g}-{law.temperature_c[-1]:g} C "
                     f"({len(law.temperature_c)})")
        node.append(f"T = {law.temperature_c[0]:g} C")
    if law.pressure_mpa:
        parts.append(f"p {law.pressure_mpa[0]:g}-{law.pressure_mpa[-1]:g} MPa "
                     f"({len(law.pressure_mpa)})")
        node.append(f"p = {law.pressure_mpa[0]:g} MPa")
    where = f"; the table below is the node at {', '.join(node)}" if shown else ""
    return " x ".join(parts) + where + "; PCHIP in v, linear in T and p, flat outside"


def _plotted_curves(material: Material) -> list:
    """(label, mu(v) law) to draw: the curve, or a surface at each of its temperature nodes
    (at its lowest pressure)."""
    law = material.surface
    if law is None or not law.temperature_c:
        return [(material.id, material.curve())]
    p_mpa = law.pressure_mpa[0] if law.pressure_mpa else 0.0
    suffix = f", p = {p_mpa:g} MPa" if law.pressure_mpa else ""
    return [(f"{material.id} T = {t:g} C{suffix}", law.at(t, p_mpa)) for t in law.temperature_c]


def _plot(materials: list[Material], plot_path: Path) -> None:
    """Write a PNG of the mu-v curves (matplotlib Agg, no global pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    import numpy as np

    if not plot_path.parent.is_dir():
        raise InputError(plot_path, "--plot", "directory does not exist")
    figure = Figure(figsize=(7.0, 4.5), dpi=100)
    FigureCanvasAgg(figure)
    axes = figure.add_subplot()
    for material in materials:
        for label, curve in _plotted_curves(material):
            v_m_s = np.linspace(curve.v_min_m_s, curve.v_max_m_s, PLOT_POINTS)
            (line,) = axes.plot(v_m_s, curve.mu_at(v_m_s), label=label)
            axes.plot(curve.speed_m_s, curve.mu_at(np.asarray(curve.speed_m_s)), "o",
                      color=line.get_color(), markersize=3)
    axes.set_xlabel("slip speed v [m/s]")
    axes.set_ylabel("friction coefficient mu [-]")
    axes.grid(True, alpha=0.3)
    axes.legend(fontsize="small")
    try:
        figure.savefig(plot_path, format="png")
    except OSError as exc:
        raise InputError(plot_path, "--plot", f"cannot write: {exc.strerror or exc}") from None


@app.command("show")
@handle_errors
def show(material_id: str = typer.Argument(..., metavar="ID",
                                           help="Material id, a glob such as 'paper-*', or a material .toml / supplier CSV."),
         plot: Path | None = typer.Option(None, "--plot", help="Write a PNG of the curve here."),
         database: Path = DatabaseOption) -> None:
    """Show a material's metadata and its curve table; optionally plot it."""
    from clutch_judder.materials.database import (is_material_file, load_database,
                                                  load_material_file, resolve_materials)

    try:
        materials = ([load_material_file(material_id, imported_by="materials show")]
                     if is_material_file(material_id) else
                     resolve_materials([material_id], load_database(database), database, "ID"))
    except InputError as exc:
        raise InputError(exc.source, "ID" if exc.field == "ID[0]" else exc.field, exc.reason,
                         line=exc.line) from None
    typer.echo("\n\n".join(_describe(m) for m in materials))
    if plot is not None:
        _plot(materials, plot)
        typer.echo(f"wrote {plot}")


def _validation_targets(paths: list[Path]) -> list[Path]:
    """Files to validate: each path as given, a directory expanded to its *.toml files."""
    targets: list[Path] = []
    for path in paths:
        targets += sorted(path.glob("*.toml")) if check_path(path).is_dir() else [path]
    return targets


@app.command("validate")
@handle_errors
def validate(paths: list[Path] | None = typer.Argument(
        None, help="Material .toml or supplier .csv files, or directories of .toml files "
                   "(default: the whole database)."),
        database: Path = DatabaseOption) -> None:
    """Check material files: 'ok <path>' per good file, one error line per bad one."""
    from clutch_judder.materials.database import load_material_file

    if not paths and not database.is_dir():
        raise InputError(database, None, "materials database directory not found")
    targets = _validation_targets(list(paths) if paths else [database])
    if not targets:
        raise InputError(None, None, "no material files to validate")
    bad = 0
    for target in targets:
        try:
            load_material_file(target, imported_by="materials validate")
        except InputError as exc:
            bad += 1
            typer.echo(f"error: {exc}", err=True)
        else:
            typer.echo(f"ok {target}")
    if bad:
        raise typer.Exit(EXIT_BAD_INPUT)


def rig_read_options(delimiter: str | None, decimal: str | None, speed_unit: str,
                     friction_radius_mm: float | None, speed_column: str | None,
                     mu_column: str | None) -> dict:
    """The CLI's rig-format options as ``read_rig_csv`` keywords (radius mm -> m)."""
    radius_m = friction_radius_mm / 1000.0 if friction_radius_mm is not None else None
    return {"delimiter": delimiter, "decimal": decimal, "speed_unit": speed_unit,
            "friction_radius_m": radius_m, "speed_column": speed_column,
            "mu_column": mu_column}


def _read_rig(csv_path: Path, **options):
    """``rigcsv.read_rig_csv`` (imported when a rig file is read)."""
    from clutch_judder.inputs.rigcsv import read_rig_csv

    return read_rig_csv(csv_path, **options)


def import_kind(exact: bool, conditions: dict) -> str:
    """"surface" with a temperature or pressure column, else "exact" or "measured"."""
    if any(column is not None for column in conditions.values()):
        return "surface"
    return "exact" if exact else "measured"


def columns_message(material: Material, rig) -> str:
    """One line: which columns and units were used, and how the curve was made."""
    note = rig.columns_note()
    if material.kind == "surface":
        how = f"surface: the points are a mu(v, T, p) grid, {surface_text(material, False)}"
    elif material.kind == "measured":
        how = (f"measured: {len(material.raw_mu)} points kept, local-quadratic smoothing, "
               f"span {material.smoothing_span:g}, sigma_mu {material.sigma_mu:.2g} "
               f"(from {material.sigma_source})")
    else:
        how = "exact: the points are the table, used as they are"
    return f"{rig.path}: {note}; {how}"


@app.command("import")
@handle_errors
def import_material(
        csv_path: Path = typer.Argument(..., metavar="CSV",
                                        help="A rig's CSV export of slip speed and mu."),
        material_id: str = typer.Option(..., "--id", help="Material id (the file stem)."),
        name: str = typer.Option(..., "--name", help="Human-readable name."),
        supplier: str = typer.Option("", "--supplier"),
        grade: str = typer.Option("", "--grade"),
        source: str | None = typer.Option(None, "--source",
                                          help="Where the data come from (default: the CSV)."),
        test_conditions: str = typer.Option("", "--test-conditions",
                                            help="Prepended to the CSV's # comment lines."),
        notes: str = typer.Option("", "--notes"),
        delimiter: str | None = typer.Option(None, "--delimiter",
                                             help="',' ';' or 'tab' (default: detected)."),
        decimal: str | None = typer.Option(None, "--decimal",
                                           help="'.' or ',' (default: detected)."),
        speed_unit: str = typer.Option("m/s", "--speed-unit",
                                       help="Unit of the speed column: m/s, rpm or km/h."),
        friction_radius_mm: float | None = typer.Option(
            None, "--friction-radius-mm", min=0.0,
            help="Mean friction radius in mm (needed for rpm: v = omega R)."),
        speed_column: str | None = typer.Option(
            None, "--speed-column", help="Header name or 0-based index (default: the one "
                                         "column named as a slip speed)."),
        mu_column: str | None = typer.Option(
            None, "--mu-column", help="Header name or 0-based index (default: the one "
                                      "column named as mu)."),
        temperature_column: str | None = typer.Option(
            None, "--temperature-column", help="Header name or index of the interface "
            "temperature [C]: the points become a mu(v, T, p) table (schema 2), on a grid."),
        pressure_column: str | None = typer.Option(
            None, "--pressure-column", help="Header name or index of the contact pressure "
            "[MPa; bar, kPa converted]: a mu(v, T, p) table axis, as --temperature-column."),
        exact: bool = typer.Option(False, "--exact", help="The points are a fitted table "
                                   "(increasing speeds), used as they are, not smoothed."),
        span: float = typer.Option(0.5, "--span", min=0.0,
                                   help="Smoothing span of measured points (fraction of "
                                        "the distinct speeds per window)."),
        out: Path | None = typer.Option(None, "--out", help="Default: <database>/<id>.toml."),
        database: Path = DatabaseOption,
        force: bool = typer.Option(False, "--force", help="Replace an existing file.")) -> None:
    """Import a rig's mu-v export into a validated material file.

    Measured points are kept as measured (sweeps, repeats) and the curve is their stated
    smoothing; --exact takes a fitted table as it is; with a temperature and/or pressure
    column the points (on a grid) are a mu(v, T, p) table. Prints the columns used (stderr).
    """
    from clutch_judder.materials import supplier_csv, toml_file
    rig = _read_rig(csv_path, **rig_read_options(delimiter, decimal, speed_unit,
                                                 friction_radius_mm, speed_column, mu_column))
    conditions = {"temperature": temperature_column, "pressure": pressure_column}
    material = supplier_csv.material_from_rig(
        rig, material_id, name, kind=import_kind(exact, conditions), span=span,
        supplier=supplier, grade=grade, source=source, test_conditions=test_conditions,
        notes=notes, condition_columns=conditions)
    target = out if out is not None else database / f"{material.id}.toml"
    if target.exists() and not force:
        raise InputError(target, None, "file exists; use --force to replace it")
    typer.echo(columns_message(material, rig), err=True)
    typer.echo(str(toml_file.write_material(material, target, overwrite=force)))
