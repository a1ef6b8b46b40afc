"""``tethered-uav hydro``: the buoy hull's BEM tables (capytaine), their figure and the comparison
with Table 1 and the authors' values."""
from __future__ import annotations

import argparse
import io
import shlex
from pathlib import Path

import numpy as np

from ..io.atomic import check_files, check_folder, write_file
from ..model.parameters import parameters
from ..scenarios import config, ranges
from . import radiation, tables


def add_parser(sub) -> None:
    h = sub.add_parser("hydro", help="the buoy's added mass, radiation damping and excitation by BEM (capytaine)")
    h.add_argument("--system", choices=tables.SYSTEMS, default="table1", help="system variant (default: table1)")
    h.add_argument("--out", default="out/hydro", help="folder of hydro_SYSTEM.npz and .png (default: out/hydro)")
    h.add_argument("--panel", type=config.option(ranges.HYDRO["panel"]), default=tables.PANEL,
                   help=f"largest panel edge, m (default {tables.PANEL}, the committed tables')")
    h.add_argument("--omega-max", type=config.option(ranges.HYDRO["omega-max"]), default=float(tables.OMEGA[-1]),
                   help=f"highest frequency, rad/s (default {tables.OMEGA[-1]:g})")
    h.add_argument("--draft", type=config.option(ranges.HYDRO["draft"]), default=None, help="draft, m (default: floating)")
    h.add_argument("--quiet", action="store_true")


def outputs(folder: Path, system: str) -> list[Path]:
    npz = tables.path(system, folder)
    return [npz, npz.with_suffix(".png")]


def command(args: argparse.Namespace, argv: str = "") -> int:
    """Mesh the hull at its draft, solve, write the table and its figure, print the comparison."""
    from ..viz.hydro import write_hydro_figure
    from . import bem
    p = parameters(args.system)
    d = tables.draft(p) if args.draft is None else args.draft
    omega = tables.OMEGA[tables.OMEGA <= args.omega_max + 1e-9]
    npz, png = outputs(check_folder(args.out, "--out"), args.system)
    check_files([npz, png], "--out")
    t = bem.hull_tables(p["l_b"], p["h_b"], d, p["m_b"], omega, tables.HEADINGS, args.panel, p["rho_w"], p["g"])
    t |= radiation.fit_arrays(t)
    t["system"] = np.str_(args.system)
    t["command"] = np.str_(argv)

    def write(fh) -> None:
        buf = io.BytesIO()
        np.savez_compressed(buf, **t)
        fh.write(buf.getvalue())
    write_file(npz, write, binary=True)
    band = tables.encounter_band(args.system)
    fitted = radiation.fits(t)
    write_hydro_figure(png, t, p, band, f"{args.system}: hull {p['l_b']:g} × {p['h_b']:g} m, draft {d:.4g} m, "
                       f"{int(t['faces'])} panels + {int(t['lid_faces'])} lid, capytaine {t['capytaine']}",
                       fitted=lambda i, w: fitted[i].response(w))
    if not args.quiet:
        print(f"{args.system}: draft {d:.4g} m, panel {args.panel:g} m ({int(t['faces'])} hull + {int(t['lid_faces'])} "
              f"lid panels), omega {omega[0]:g}-{omega[-1]:g} rad/s ({omega.size}), encounter band of the "
              f"system's scenarios {band[0]:.3g}-{band[1]:.3g} rad/s; capytaine {t['capytaine']}")
        print(tables.markdown(args.system, t))
        print("radiation fits (B(ω) within {:.0%} of its peak): ".format(radiation.TOLERANCE) + ", ".join(
            f"{tables.MODES[i]} order {f.order} ({f.error:.2%})" for i, f in fitted.items()))
        print(f"wrote {npz} and {png}")
    return 0


def command_line(args: argparse.Namespace) -> str:
    """The command as typed, recorded in the table."""
    parts = ["tethered-uav", "hydro", "--system", args.system, "--out", str(args.out)]
    parts += ["--panel", f"{args.panel:g}", "--omega-max", f"{args.omega_max:g}"]
    parts += ["--draft", f"{args.draft:g}"] if args.draft is not None else []
    return shlex.join(parts)
