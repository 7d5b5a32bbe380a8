"""``tinfit stats``: counts and triangle angles of a mesh, beside Miles' Poisson–Delaunay density."""

from __future__ import annotations

SUMMARY = "counts and triangle angles of a mesh, beside Miles' Poisson–Delaunay density"
EXAMPLES = """\
examples:
  $ tinfit stats tile.glb
  $ tinfit stats tile.obj --json | jq .min_angle_deg
"""


def add_parser(sub, parents) -> None:
    st = sub.add_parser("stats", help=SUMMARY, description=SUMMARY[0].upper() + SUMMARY[1:] + ".", epilog=EXAMPLES, parents=parents)
    st.add_argument("mesh", help="mesh: .obj .ply .stl .glb")
    st.add_argument("--json", action="store_true", help="print the statistics as JSON")
    st.set_defaults(run=run)


def run(args) -> int:
    import json

    from tinfit.display.stats import format_stats, mesh_stats
    from tinfit.io.mesh.read import read_mesh

    mesh = read_mesh(args.mesh)
    stats = mesh_stats(mesh.vertices, mesh.triangles)
    print(json.dumps({"mesh": args.mesh, **stats}, indent=2) if args.json else format_stats(stats, args.mesh))
    return 0


