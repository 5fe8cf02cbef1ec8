#!/usr/bin/env python3
"""Real-reader checks of `jam export`: run a tiny experiment, export it in every format, and
read each file back with the reader its users use: ASE (extended XYZ, LAMMPS dump), LAMMPS
itself (`read_data`), meshio (VTK). The reference values come from jam's own tables read
with pyarrow (frames.parquet, particles.parquet, contacts.parquet of the last dump, which is
the run's final state).

Usage: check_exports.py JAM_BINARY WORK_DIR
Exit 0 when every check passes, 1 when one fails. A reader that is not installed is SKIPPED
with the reason printed (exit 0 if all that ran passed); `--require-all` makes a skip fail.
"""
import math
import os
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
failures = []
skips = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


def skip(what, why):
    print(f"SKIP {what}: {why}")
    skips.append(what)


def close(a, b, rel=1e-9):
    return abs(a - b) <= rel * max(abs(a), abs(b), 1e-300)


def run(cmd, **kw):
    print("$ " + " ".join(cmd))
    return subprocess.run(cmd, check=True, text=True, capture_output=True, **kw)


def reference(run_dir):
    """jam's own numbers for the last dump, through pyarrow."""
    import pyarrow.parquet as pq

    frames = pq.read_table(os.path.join(run_dir, "frames.parquet")).to_pylist()
    last = frames[-1]
    h = [[last[f"cell_{a}{b}"] for b in "xyz"] for a in "xyz"]
    parts = [
        r for r in pq.read_table(os.path.join(run_dir, "particles.parquet")).to_pylist()
        if r["record"] == last["record"]
    ]
    contacts = [
        r for r in pq.read_table(os.path.join(run_dir, "contacts.parquet")).to_pylist()
        if r["record"] == last["record"]
    ]
    print(f"jam: {len(frames)} dumps; last: record {last['record']}, step {last['step']}, "
          f"{len(parts)} particles, {len(contacts)} contacts, H = {h}")
    return frames, h, parts, contacts


def check_cell(name, cell_rows, h):
    """`cell_rows` are cell vectors (ASE's convention), H has them as columns."""
    ok = all(close(cell_rows[c][r], h[r][c]) or (h[r][c] == 0 and abs(cell_rows[c][r]) < 1e-18)
             for r in range(3) for c in range(3))
    check(ok, f"{name}: cell equals jam's H to 1e-9 relative")


def check_ase_xyz(out, frames, h, parts):
    try:
        import ase.io
    except ImportError as e:
        return skip("ASE extended XYZ", e)
    atoms = ase.io.read(os.path.join(out, "last.xyz"))
    print(f"ase.io.read(last.xyz): {len(atoms)} atoms, pbc {atoms.pbc.tolist()}, "
          f"cell {atoms.cell.array.tolist()}, arrays {sorted(atoms.arrays)}")
    check(len(atoms) == len(parts), f"ASE XYZ: {len(atoms)} atoms == {len(parts)}")
    check_cell("ASE XYZ", atoms.cell.array.tolist(), h)
    radii = atoms.arrays.get("radius")
    check(radii is not None and all(close(r, p["radius"]) for r, p in zip(radii, parts)),
          "ASE XYZ: radius column equals particles.parquet")
    every = ase.io.read(os.path.join(out, "all.xyz"), index=":")
    print(f"ase.io.read(all.xyz, index=':'): {len(every)} frames")
    check(len(every) == len(frames), f"ASE XYZ: {len(every)} frames == {len(frames)} dumps")


def check_ase_dump(out, frames, h, parts):
    try:
        import ase.io
    except ImportError as e:
        return skip("ASE LAMMPS dump", e)
    every = ase.io.read(os.path.join(out, "all.dump"), format="lammps-dump-text", index=":")
    atoms = every[-1]
    print(f"ase.io.read(all.dump, format='lammps-dump-text', index=':'): {len(every)} frames, "
          f"last {len(atoms)} atoms, cell {atoms.cell.array.tolist()}")
    check(len(every) == len(frames), f"ASE dump: {len(every)} frames == {len(frames)} dumps")
    check(len(atoms) == len(parts), f"ASE dump: {len(atoms)} atoms == {len(parts)}")
    check_cell("ASE dump", atoms.cell.array.tolist(), h)


def check_lammps(out, h, parts):
    lmp = shutil.which("lmp") or shutil.which("lmp_serial")
    if lmp is None:
        return skip("LAMMPS read_data", "no `lmp` or `lmp_serial` on PATH (apt-get install lammps)")
    deck = os.path.join(out, "in.read")
    with open(deck, "w") as f:
        f.write("units si\natom_style sphere\nboundary p p p\nread_data last.data\n"
                'print "JAM natoms $(atoms) lx $(lx:%.17g) ly $(ly:%.17g) lz $(lz:%.17g) '
                'xy $(xy:%.17g) xz $(xz:%.17g) yz $(yz:%.17g)"\n')
    r = run([lmp, "-in", "in.read", "-log", "none", "-screen", "log.screen"],
            cwd=out)
    text = open(os.path.join(out, "log.screen")).read()
    print("LAMMPS said:\n" + "".join("  " + l + "\n" for l in text.splitlines()))
    line = next((l for l in text.splitlines() if l.startswith("JAM natoms")), None)
    check(line is not None, "LAMMPS: read_data succeeded and printed the box")
    if line is None:
        return
    v = line.split()
    got = {v[k]: float(v[k + 1]) for k in range(1, len(v) - 1, 2)}
    check(int(got["natoms"]) == len(parts), f"LAMMPS: {int(got['natoms'])} atoms == {len(parts)}")
    want = {"lx": h[0][0], "ly": h[1][1], "lz": h[2][2],
            "xy": h[0][1], "xz": h[0][2], "yz": h[1][2]}
    check(all(close(got[k], want[k]) or (want[k] == 0 and got[k] == 0) for k in want),
          f"LAMMPS: box {[got[k] for k in want]} equals jam's H {list(want.values())}")


def check_meshio(out, parts, contacts):
    try:
        import meshio
    except ImportError as e:
        return skip("meshio VTK", e)
    m = meshio.read(os.path.join(out, "last.vtk"))
    print(f"meshio.read(last.vtk): {len(m.points)} points, cells "
          f"{[(c.type, len(c.data)) for c in m.cells]}, point_data {sorted(m.point_data)}")
    check(len(m.points) == len(parts), f"meshio particles: {len(m.points)} points == {len(parts)}")
    want = {"radius", "mass", "velocity", "spin", "force", "contacts", "rattler"}
    check(want <= set(m.point_data), f"meshio particles: point data has {sorted(want)}")
    check(all(close(r, p["radius"]) for r, p in zip(m.point_data["radius"], parts)),
          "meshio particles: radius equals particles.parquet")
    c = meshio.read(os.path.join(out, "last.contacts.vtk"))
    lines = sum(len(b.data) for b in c.cells if b.type == "line")
    print(f"meshio.read(last.contacts.vtk): {len(c.points)} points, {lines} lines, "
          f"cell_data {sorted(c.cell_data)}")
    check(lines == len(contacts), f"meshio contacts: {lines} lines == {len(contacts)} contacts")
    check({"force", "fn", "ft", "sliding"} <= set(c.cell_data),
          "meshio contacts: cell data has force, fn, ft, sliding")
    if contacts:
        f = c.cell_data["force"][0]
        ref = [math.sqrt(r["fn"] ** 2 + r["ft_x"] ** 2 + r["ft_y"] ** 2 + r["ft_z"] ** 2)
               for r in contacts]
        check(all(close(a, b) for a, b in zip(f, ref)),
              "meshio contacts: |f| equals sqrt(fn^2 + |ft|^2) of contacts.parquet")


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    require_all = "--require-all" in sys.argv
    if len(args) != 2:
        sys.exit(__doc__)
    jam, work = os.path.abspath(args[0]), os.path.abspath(args[1])
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    results, out = os.path.join(work, "results"), os.path.join(work, "export")
    run([jam, "run", os.path.join(HERE, "tiny.jam"), "--out", results, "--quiet"])
    run_dir = os.path.join(results, "tiny", "base")
    for fmt, name, record in [("xyz", "last.xyz", "last"), ("xyz", "all.xyz", "all"),
                              ("lammps-data", "last.data", "last"),
                              ("lammps-dump", "all.dump", "all"), ("vtk", "last.vtk", "last")]:
        r = run([jam, "export", run_dir, "--record", record, "--format", fmt,
                 "--out", os.path.join(out, name)])
        print(r.stderr.strip())
    try:
        frames, h, parts, contacts = reference(run_dir)
    except ImportError as e:
        skip("every reader", f"pyarrow is needed for jam's reference numbers ({e})")
        sys.exit(1 if require_all else 0)
    check(abs(h[0][2]) > 0, "the cell is triclinic (sheared in xz)")
    check(len(contacts) > 0, "the packing has contacts")
    check_ase_xyz(out, frames, h, parts)
    check_ase_dump(out, frames, h, parts)
    check_lammps(out, h, parts)
    check_meshio(out, parts, contacts)
    print(f"{len(failures)} failed, {len(skips)} skipped")
    sys.exit(1 if failures or (require_all and skips) else 0)


if __name__ == "__main__":
    main()
