"""Batch rendering and animations on dask.distributed: local workers, an external
cluster on loopback, resuming, per-job failures, rejected manifests, GIF/MP4.

Every test renders tiny frames (64x64) of GRAPH with cheap overrides.  GRAPH is the
hatched brain until the fibers issue's fig01 preset lands; switch it there.
"""
from __future__ import annotations

import contextlib
import io
import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from scipy.ndimage import binary_dilation

from inkgraph.cli import main
from inkgraph.executor import Executor, FrameRequest
from inkgraph.graphfile import load_graph
from inkgraph.manifest import RECORD_KEY, check_manifest, manifest_schema
from inkgraph.resources import presets_root

REPO = Path(__file__).resolve().parent.parent
GRAPH = presets_root() / "hatched_brain.json"  # -> fig01.json once the fibers preset exists
CHEAP = {"iso.step": 2, "ssao.samples": 8}  # coarser marching cubes: 64x64 frames don't show it
SIZE = "64x64"
VIEWS = [{"view.azimuth": a, "view.elevation": e} for a, e in ((0, 0), (60, 0), (120, 10), (180, 0), (240, -10), (300, 20))]
STYLES = {"fine": {}, "bold": {"hatch.spacing": 9.0, "hatch.width": 2.0, "hatch.directions": [[0, 0, 1]], "hatch.lit": 0.95}}


def cli(*args) -> tuple[int, str, str]:
    """Run the `inkgraph` command in this process; (status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in args])
    return code, out.getvalue(), err.getvalue()


def write_manifest(folder: Path, jobs: list[dict], graph: Path = GRAPH, name: str = "manifest.json") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    doc = {
        "format_version": 1,
        "defaults": {"graph": os.path.relpath(graph, folder), "size": SIZE, "ssaa": 1, "set": CHEAP},
        "jobs": jobs,
    }
    path = folder / name
    path.write_text(json.dumps(doc, indent=2))
    return path


def twelve_jobs() -> list[dict]:
    return [
        {"output": f"figs/{style}_{i}.png", "set": {**view, **over}}
        for style, over in STYLES.items()
        for i, view in enumerate(VIEWS)
    ]


def reference(overrides: dict, size=(64, 64), graph: Path = GRAPH) -> np.ndarray:
    """The same render in this process: what each batch output must equal."""
    g = load_graph(graph)
    for target, value in {**CHEAP, **overrides}.items():
        g.set_param(target, value)
    ex = Executor(g)
    try:
        return ex.render_array(FrameRequest.make(g, size=size, ssaa=1))
    finally:
        ex.release()


def pixels(path: Path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGBA"))


def log_lines(path: Path) -> list[str]:
    """The job lines of the log's last run (the log is appended to, run after run)."""
    text = path.read_text()
    last = text[text.rindex("# inkgraph "):]
    return [l for l in last.splitlines() if not l.startswith("#")]


def port_in_use(port: int) -> socket.socket | None:
    """Hold 127.0.0.1:``port`` (a socket to close) unless something holds it already."""
    s = socket.socket()
    try:
        s.bind(("127.0.0.1", port))
        s.listen()
        return s
    except OSError:  # taken already: the condition the test wants
        s.close()
        return None


# ---------------------------------------------------------------- local cluster
@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """The 12-job manifest (6 views x 2 styles), rendered once over 2 local workers."""
    folder = tmp_path_factory.mktemp("batch")
    manifest = write_manifest(folder, twelve_jobs())
    code, out, err = cli("batch", manifest, "--workers", "2")
    return manifest, code, out, err


def test_twelve_jobs_over_two_local_workers(rendered, gl):
    manifest, code, out, err = rendered
    assert code == 0, err
    assert err == ""
    assert out.splitlines()[-1].startswith("12 jobs: 12 rendered, 0 skipped (up to date), 0 failed in ")
    assert "on a local cluster of 2 workers" in out
    jobs = twelve_jobs()
    for job in jobs:
        path = manifest.parent / job["output"]
        img = pixels(path)
        assert img.shape == (64, 64, 4)
        np.testing.assert_array_equal(img, reference(job["set"]), err_msg=job["output"])
        ink = img[..., 0] < 128
        assert 0.02 < ink.mean() < 0.5, job["output"]  # hatching on the brain, paper around it
        assert (img[0] == 255).all() and (img[-1] == 255).all()
        record = json.loads(Image.open(path).info[RECORD_KEY])
        assert record["inkgraph"] == "0.1.0" and record["frame"]["size"] == [64, 64]
        assert dict(map(tuple, record["overrides"])) == {**CHEAP, **job["set"]}
    # the styles differ, and so do the views
    a, b = pixels(manifest.parent / "figs/fine_0.png"), pixels(manifest.parent / "figs/bold_0.png")
    assert (a != b).any(axis=-1).mean() > 0.02
    assert (pixels(manifest.parent / "figs/fine_1.png") != a).any(axis=-1).mean() > 0.02
    # one log line per job, beside the manifest; the iso-surface is shared per worker
    log = manifest.with_suffix(".log").read_text()
    lines = log_lines(manifest.with_suffix(".log"))
    assert len(lines) == 12 and all(" ok " in l for l in lines)
    pinned = [l for l in log.splitlines() if l.startswith("# worker tcp://127.0.0.1:")]
    assert len(pinned) == 2  # each worker's EGL device (none is a GPU on a llvmpipe machine)
    from inkgraph.gpu.devices import gpu_devices
    if not gpu_devices():
        assert all(l.endswith(": default EGL device (no GPU found)") for l in pinned)
    workers = {l.split(" on ")[1].split(" ran ")[0] for l in lines}
    assert len(workers) <= 2
    iso_runs = sum("iso" in l.split(" ran ")[1].split(",") for l in lines)
    assert 1 <= iso_runs <= len(workers)


def test_second_run_skips_all_then_force_redoes(rendered):
    manifest, code, _, _ = rendered
    assert code == 0
    outputs = [manifest.parent / j["output"] for j in twelve_jobs()]
    stamps = [p.stat().st_mtime_ns for p in outputs]
    before = [pixels(p) for p in outputs]
    code, out, err = cli("batch", manifest, "--workers", "2")
    assert code == 0, err
    assert out == f"12 jobs: 0 rendered, 12 skipped (up to date), 0 failed in {out.split(' in ')[1].split(' s')[0]} s; log: {manifest.with_suffix('.log')}\n"
    assert [p.stat().st_mtime_ns for p in outputs] == stamps
    assert all("skipped" in l for l in log_lines(manifest.with_suffix(".log")))

    code, out, err = cli("batch", manifest, "--workers", "2", "--force")
    assert code == 0, err
    assert "12 jobs: 12 rendered, 0 skipped" in out
    assert all(p.stat().st_mtime_ns != s for p, s in zip(outputs, stamps))
    for p, old in zip(outputs, before):
        np.testing.assert_array_equal(pixels(p), old)

    # a changed override re-renders exactly that job
    doc = json.loads(manifest.read_text())
    doc["jobs"][4]["set"]["hatch.spacing"] = 5.0
    manifest.write_text(json.dumps(doc))
    stamps = [p.stat().st_mtime_ns for p in outputs]
    code, out, err = cli("batch", manifest, "--workers", "2")
    assert code == 0, err
    assert "12 jobs: 1 rendered, 11 skipped" in out
    assert [p.stat().st_mtime_ns != s for p, s in zip(outputs, stamps)] == [i == 4 for i in range(12)]


def test_a_batch_from_the_command_line_tells_where_the_time_went(tmp_path):
    """The real command, with Dask's default dashboard port taken: no word from Dask,
    a line before anything renders, and a summary that counts from the command's
    start in parts that add up; the log keeps every run."""
    import re
    import time

    (tmp_path / "m.json").write_text(json.dumps({
        "format_version": 1, "defaults": {"graph": "hatched_brain", "size": "48x48", "ssaa": 1, "set": CHEAP},
        "jobs": [{"output": "a.png"}, {"output": "b.png", "set": {"view.azimuth": 90}}]}))
    held = port_in_use(8787)
    try:
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-m", "inkgraph.cli", "batch", "m.json", "--workers", "1"],
                           capture_output=True, text=True, cwd=tmp_path, timeout=300)
        wall = time.perf_counter() - t0
    finally:
        if held:
            held.close()
    assert p.returncode == 0, p.stderr
    assert p.stderr == ""  # old: "warning: Port 8787 is already in use. ..."
    lines = p.stdout.splitlines()
    assert lines[0] == "starting a local cluster of 1 worker..."
    assert lines[1].startswith("rendering 2 jobs on a local cluster of 1 worker (up in ")
    assert [l.split()[:2] for l in lines[2:4]] == [["[1/2]", "ok"], ["[2/2]", "ok"]]
    m = re.fullmatch(r"2 jobs: 2 rendered, 0 skipped \(up to date\), 0 failed in ([\d.]+) s on a local cluster of 1 worker: "
                     r"([\d.]+) s loading and checking, ([\d.]+) s starting the cluster, ([\d.]+) s rendering "
                     r"\(the first job after ([\d.]+) s, then [\d.]+ jobs/s\), ([\d.]+) s closing the cluster; log: m.log", lines[4])
    assert m, lines[4]
    total, prepare, start, render, first, close = map(float, m.groups())
    assert abs(prepare + start + render + close - total) <= 0.25  # the parts add up (each rounded)
    assert first <= render
    # from the process's start: Python and the imports count (old: from the cluster's start)
    # (the process's exit after the summary line is all it leaves out; loose for a loaded machine)
    assert prepare >= 0.3 and wall - 5.0 <= total <= wall + 0.1
    log = (tmp_path / "m.log").read_text()
    p2 = subprocess.run([sys.executable, "-m", "inkgraph.cli", "batch", "m.json"], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert p2.returncode == 0 and p2.stdout.startswith("2 jobs: 0 rendered, 2 skipped (up to date)"), p2.stderr
    appended = (tmp_path / "m.log").read_text()
    assert appended.startswith(log)  # old: the second run overwrote the first's lines
    assert appended.count("# inkgraph 0.1.0 batch of m.json") == 2
    assert [l.split()[2] for l in log_lines(tmp_path / "m.log")] == ["skipped", "skipped"]


def test_the_dashboard_needs_bokeh(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "bokeh", None)  # not installed
    manifest = write_manifest(tmp_path, twelve_jobs()[:1])
    code, out, err = cli("batch", manifest, "--workers", "1", "--dashboard")
    assert (code, out, err) == (2, "", "error: --dashboard needs the bokeh package (pip install 'bokeh>=3.1')\n")
    assert not manifest.with_suffix(".log").exists() and not (tmp_path / "figs").exists()


def test_bad_rows_reject_the_manifest_before_anything_runs(tmp_path):
    jobs = twelve_jobs()
    jobs[2]["set"]["hatc.spacing"] = 9  # no such node
    jobs[6]["output"] = "figs/bold_0.jpg"  # not an image type inkgraph writes
    jobs[7]["ssaa"] = 12
    jobs[9]["output"] = jobs[10]["output"]
    manifest = write_manifest(tmp_path, jobs)
    code, out, err = cli("batch", manifest, "--workers", "2")
    assert code == 2
    assert out == ""
    m = str(manifest)
    assert err.splitlines() == [
        f"error: {m}: job 8: ssaa = 12: Input should be less than or equal to 8",
        f"error: {m}: job 3 (figs/fine_2.png): set 'hatc.spacing': no node 'hatc' (did you mean 'hatch'?)",
        f"error: {m}: job 7 (figs/bold_0.jpg): output '{tmp_path}/figs/bold_0.jpg': unsupported image extension '.jpg' (use .png, .tif or .tiff)",
        f"error: {m}: job 11 (figs/bold_4.png): writes '{tmp_path}/figs/bold_4.png', as job 10 does",
    ]
    assert not (tmp_path / "figs").exists()
    assert not manifest.with_suffix(".log").exists()


def test_csv_manifest_rows_and_a_bad_row(tmp_path):
    graph = os.path.relpath(GRAPH, tmp_path)
    (tmp_path / "jobs.csv").write_text(
        "graph,output,size,view.azimuth,set\n"
        f"{graph},a.png,64x64,30,iso.step=2\n"
        f"{graph},b.png,64x64,sideways,iso.step=2;hatch.spacing=9\n"
        f"{graph},c.png,64x0,90,iso.step=2\n"
    )
    code, out, err = cli("batch", tmp_path / "jobs.csv")
    assert code == 2
    m = tmp_path / "jobs.csv"
    assert err.splitlines() == [
        f"error: {m}: row 3 (line 4): size = '64x0': expected 'WIDTHxHEIGHT' in pixels of at least 1, such as '935x888'",
        f"error: {m}: row 2 (line 3) (b.png): set 'view.azimuth' = 'sideways': Input should be a valid number, unable to parse string as a number",
    ]
    assert not any(tmp_path.glob("*.png"))


def test_csv_manifest_plans_its_rows(tmp_path):
    (tmp_path / "jobs.csv").write_text("output,view.azimuth,hatch.spacing,set\nout/a.png,30,,iso.step=2\nout/b.tif,,9.5,\n")
    jobs = check_manifest(tmp_path / "jobs.csv", graph=GRAPH)
    assert [j.label for j in jobs] == ["row 1 (line 2)", "row 2 (line 3)"]
    assert [j.output for j in jobs] == [str(tmp_path / "out/a.png"), str(tmp_path / "out/b.tif")]
    assert [dict(j.overrides) for j in jobs] == [{"view.azimuth": 30, "iso.step": 2}, {"hatch.spacing": 9.5}]
    assert jobs[0].graph == str(GRAPH.resolve()) and jobs[0].size == (935, 888) and jobs[0].ssaa == 2


def test_a_manifest_may_name_presets(tmp_path):
    """A graph given by a bare name that is no file beside the manifest is the preset."""
    doc = {"format_version": 1, "defaults": {"graph": "hatched_brain", "size": SIZE},
           "jobs": [{"output": "a.png"}, {"output": "b.png", "graph": "fig07_stipple_gray_matter.json"}]}
    (tmp_path / "m.json").write_text(json.dumps(doc))
    jobs = check_manifest(tmp_path / "m.json")
    assert [j.graph for j in jobs] == [str(GRAPH), str(presets_root() / "fig07_stipple_gray_matter.json")]
    (tmp_path / "fig07_stipple_gray_matter.json").write_text(GRAPH.read_text())  # a file there comes first
    assert check_manifest(tmp_path / "m.json")[1].graph == str(tmp_path / "fig07_stipple_gray_matter.json")


def test_data_paths_in_overrides_resolve_against_the_manifest(tmp_path):
    (tmp_path / "sub").mkdir()
    m = write_manifest(tmp_path / "sub", [{"output": "a.png", "set": {"t1.path": "scans/s01_t1.nii.gz"}}, {"output": "b.png", "set": {"t1.path": "builtin:icbm152_2009a/t1.nii.gz"}}])
    jobs = check_manifest(m)
    assert dict(jobs[0].overrides)["t1.path"] == str(tmp_path / "sub/scans/s01_t1.nii.gz")
    assert dict(jobs[1].overrides)["t1.path"] == "builtin:icbm152_2009a/t1.nii.gz"


def test_example_manifest_matches_the_schema_and_plans():
    jsonschema = pytest.importorskip("jsonschema")
    example = REPO / "docs/examples/batch_manifest.json"
    doc = json.loads(example.read_text())
    jsonschema.validate(doc, manifest_schema())
    jobs = check_manifest(example)
    assert len(jobs) >= 6
    assert all(Path(j.output).parent.is_relative_to(example.parent) for j in jobs)
    assert {Path(j.graph).name for j in jobs} == {"fig01_in_situ.json"}
    styles = {dict(j.overrides).get("composite.style") for j in jobs}
    assert styles == {"screen", "print"}
    code, out, _ = cli("schema", "--manifest")
    assert code == 0 and json.loads(out)["title"] == "inkgraph batch manifest"


def test_docs_describe_the_example_manifest_as_it_is():
    example = json.loads((REPO / "docs/examples/batch_manifest.json").read_text())
    doc = (REPO / "docs/batch.md").read_text()
    section = doc[doc.index("## Manifests"):doc.index("Each job has an `output`")]
    prose = " ".join(section.split("```")[0].split())
    # the excerpt: the example's own defaults, and jobs that are the example's
    excerpt = json.loads(section.split("```json\n", 1)[1].split("```", 1)[0])
    assert excerpt["defaults"] == example["defaults"]
    assert excerpt["jobs"] and all(job in example["jobs"] for job in excerpt["jobs"])
    # the prose: its graph, its number of figures, each view and style it renders, its size
    graph = Path(example["defaults"]["graph"]).name
    assert f"`graphs/{graph}`" in prose and "hatched brain" not in prose
    count = {6: "six", 8: "eight", 10: "ten", 12: "twelve"}[len(example["jobs"])]
    assert f"{count} figures" in prose and f"Two of its {count} jobs" in prose
    w, h = example["defaults"]["size"].split("x")
    assert f"{w}×{h} at ssaa {example['defaults']['ssaa']}" in prose
    for job in example["jobs"]:
        style = job["set"]["composite.style"]
        assert f"`{style}`" in prose, style
        if "view.elevation" in job["set"]:
            assert f"(elevation {job['set']['view.elevation']})" in prose
        else:
            assert f"(azimuth {job['set']['view.azimuth']})" in prose
        assert Path(job["output"]).name.split("_")[0] in ("screen", "print")


# ------------------------------------------------------- a cluster on loopback
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def loopback_cluster(folder: Path, protocol: str = "tcp", options=(), security=None, worker_name=None):
    """`dask scheduler` and one `dask worker` as separate processes, on 127.0.0.1 only
    (their HTTP endpoints too: --no-dashboard alone leaves one on every interface);
    ``options`` go to both commands (TLS files), ``security`` to the client that waits for
    the worker.  Yields ``(address, worker)``."""
    from dask.distributed import Client

    port = _free_port()
    address = f"{protocol}://127.0.0.1:{port}"
    http = ["--dashboard-address", "127.0.0.1:0"]
    logs = [open(folder / "scheduler.log", "w"), open(folder / "worker.log", "w")]
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--protocol", protocol,
                               "--port", str(port), *http, *options],
                              stdout=logs[0], stderr=subprocess.STDOUT, cwd=folder)]
    try:
        name = ["--name", worker_name] if worker_name else []
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "dask", "worker", address, "--host", "127.0.0.1", "--no-nanny", "--nthreads", "1",
             *http, "--local-directory", str(folder / "scratch"), *name, *options],
            stdout=logs[1], stderr=subprocess.STDOUT, cwd=folder))
        client = Client(address, security=security, timeout=60)
        client.wait_for_workers(1, timeout=60)
        (worker,) = client.scheduler_info()["workers"]
        client.close()
        yield address, worker
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=5)  # dask sometimes lingers in its own shutdown
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for f in logs:
            f.close()


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    """A plain-TCP scheduler and worker on loopback."""
    with loopback_cluster(tmp_path_factory.mktemp("cluster"), options=["--no-dashboard"], worker_name="loopback-worker") as cluster:
        yield cluster


def test_batch_through_an_external_scheduler(dask_cluster, tmp_path, gl):
    address, worker = dask_cluster
    assert worker.startswith("tcp://127.0.0.1:")
    jobs = twelve_jobs()[::3]
    manifest = write_manifest(tmp_path, jobs)
    code, out, err = cli("batch", manifest, "--scheduler", address)
    assert code == 0, err
    assert "4 jobs: 4 rendered, 0 skipped (up to date), 0 failed in " in out
    assert f"on the cluster at {address} (1 worker)" in out
    for job in jobs:
        np.testing.assert_array_equal(pixels(tmp_path / job["output"]), reference(job["set"]))
    lines = log_lines(manifest.with_suffix(".log"))
    assert len(lines) == 4 and all(f" on {worker} ran " in l for l in lines)
    assert sum("iso" in l.split(" ran ")[1].split(",") for l in lines) <= 1  # one worker, one surface


def test_a_missing_data_file_fails_its_job_alone(dask_cluster, tmp_path):
    address, _ = dask_cluster
    jobs = twelve_jobs()[:5]
    jobs[2]["set"]["t1.path"] = "scans/missing_t1.nii.gz"
    manifest = write_manifest(tmp_path, jobs)
    code, out, err = cli("batch", manifest, "--scheduler", address)
    assert code == 2
    message = f"node 't1' (VolumeSource): {tmp_path}/scans/missing_t1.nii.gz: no such file"
    assert err.splitlines() == [f"error: job 3 (figs/fine_2.png): {message}"]
    assert "5 jobs: 4 rendered, 0 skipped (up to date), 1 failed in " in out
    assert [(tmp_path / j["output"]).exists() for j in jobs] == [True, True, False, True, True]
    log = manifest.with_suffix(".log").read_text()
    assert "failed  job 3 (figs/fine_2.png)" in log and f"    error: {message}\n" in log
    # the good jobs are done: a second run retries only the failed one
    code, out, err = cli("batch", manifest, "--scheduler", address)
    assert code == 2 and "5 jobs: 0 rendered, 4 skipped (up to date), 1 failed" in out


def test_bad_scheduler_address_is_one_error(tmp_path):
    manifest = write_manifest(tmp_path, twelve_jobs()[:1])
    code, _, err = cli("batch", manifest, "--scheduler", "127.0.0.1:1")
    assert code == 2
    assert err == "error: --scheduler '127.0.0.1:1': expected an address such as tcp://HOST:PORT\n"


# ------------------------------------------------------------------ animations
ANIM = ["--size", SIZE, "--ssaa", "1"] + [a for k, v in CHEAP.items() for a in ("--set", f"{k}={v}")]


def test_animate_turntable_gif(dask_cluster, tmp_path, gl):
    address, _ = dask_cluster
    out = tmp_path / "turn.gif"
    code, stdout, err = cli("animate", GRAPH, "-o", out, "--frames", "6", "--turntable", "--fps", "10", "--scheduler", address, *ANIM)
    assert code == 0, err
    assert stdout.splitlines()[-1] == f"wrote {out} (6 frames, 64x64, 10 fps)"
    assert not (tmp_path / ".turn.gif.frames").exists()
    gif = Image.open(out)
    assert gif.n_frames == 6 and gif.size == (64, 64)
    assert gif.info["loop"] == 0 and gif.info["duration"] == 100
    for i in range(6):
        gif.seek(i)
        frame = np.asarray(gif.convert("L"))
        np.testing.assert_array_equal(frame, reference({"view.azimuth": 60.0 * i})[..., 0], err_msg=f"frame {i}")


def test_animate_on_a_local_cluster_says_what_it_does(tmp_path):
    """A preset by name; Dask's dashboard port taken and not a word about it; a line
    before the first frame; the summary counts the video's writing too."""
    out = tmp_path / "turn.gif"
    held = port_in_use(8787)
    try:
        code, stdout, err = cli("animate", "hatched_brain", "-o", out, "--frames", "2", "--workers", "1", *ANIM)
    finally:
        if held:
            held.close()
    assert code == 0, err
    assert err == ""  # old: "warning: Port 8787 is already in use. ..."
    lines = stdout.splitlines()
    assert lines[0] == "starting a local cluster of 1 worker..."
    assert lines[1].startswith("rendering 2 jobs on a local cluster of 1 worker (up in ")
    assert lines[-2].startswith("2 jobs: 2 rendered, 0 skipped (up to date), 0 failed in ")
    assert " s loading and checking, " in lines[-2] and lines[-2].endswith(" s closing the cluster and writing the video")
    assert lines[-1] == f"wrote {out} (2 frames, 64x64, 12 fps)"
    assert Image.open(out).n_frames == 2


def test_animate_zoom_mp4(dask_cluster, tmp_path, gl):
    ffmpeg = pytest.importorskip("imageio_ffmpeg")
    address, _ = dask_cluster
    out = tmp_path / "zoom.mp4"
    code, stdout, err = cli("animate", GRAPH, "-o", out, "--frames", "5", "--zoom", "1:2", "--scheduler", address, *ANIM)
    assert code == 0, err
    reader = ffmpeg.read_frames(str(out))
    meta = next(reader)
    assert tuple(meta["size"]) == (64, 64) and meta["fps"] == 12
    frames = [np.frombuffer(f, np.uint8).reshape(64, 64, 3) for f in reader]
    assert len(frames) == 5
    for i, f in enumerate(frames):
        ref = reference({"view.zoom": 1 + 0.25 * i})[..., :3].astype(float)
        assert np.abs(f.astype(float) - ref).mean() < 12, f"frame {i}"  # H.264 at CRF 18 on line art
    # zooming in inks more of the frame
    assert (frames[4][..., 0] < 128).mean() > 1.5 * (frames[0][..., 0] < 128).mean()


def _far(a: np.ndarray, b: np.ndarray) -> float:
    """Share of ink pixels of either frame more than a pixel from the other's ink:
    0 when the lines only slid (coherent), large when they jumped (flicker)."""
    ia, ib = a < 128, b < 128
    return float(((ib & ~binary_dilation(ia)).sum() + (ia & ~binary_dilation(ib)).sum()) / (ia.sum() + ib.sum()))


def test_turntable_frames_are_coherent(dask_cluster, tmp_path, gl):
    address, _ = dask_cluster
    folder = tmp_path / "frames"
    code, stdout, err = cli("animate", GRAPH, "-o", f"{folder}/", "--frames", "4", "--turntable", "4", "--scheduler", address, *ANIM)
    assert code == 0, err
    names = sorted(p.name for p in folder.glob("*.png"))
    assert names == ["frame_0000.png", "frame_0001.png", "frame_0002.png", "frame_0003.png"]
    frames = [pixels(folder / n)[..., 0] for n in names]  # azimuth 0, 1, 2, 3 degrees
    for a, b in zip(frames, frames[1:]):
        assert (a != b).mean() < 0.05  # a 1 degree step changes few pixels of the image
        assert _far(a, b) < 0.15  # and those only beside lines that were there
    # the measure does catch hatching that jumps: planes shifted by half a line spacing
    # (with octave adaptation lines lie every d/2, so half their spacing is d/4)
    g = load_graph(GRAPH)
    for target, value in CHEAP.items():
        g.set_param(target, value)
    ex = Executor(g)
    d, blend = ex.node("hatch").spacing_mm(ex.prepare(FrameRequest.make(g, size=(64, 64), ssaa=1)))
    ex.release()
    shift = d / 4 if blend >= 0 else d / 2
    assert _far(frames[0], reference({"hatch.offset": shift})[..., 0]) > 0.25
    # a frames folder resumes: everything is up to date
    code, stdout, err = cli("animate", GRAPH, "-o", f"{folder}/", "--frames", "4", "--turntable", "4", "--scheduler", address, *ANIM)
    assert code == 0 and "4 jobs: 0 rendered, 4 skipped (up to date)" in stdout


def test_a_sweep_that_moves_nothing_changes_nothing(dask_cluster, tmp_path):
    address, _ = dask_cluster
    folder = tmp_path / "sweep"
    # the object id re-extracts the surface every frame, at the same place
    code, _, err = cli("animate", GRAPH, "-o", f"{folder}/", "--frames", "4", "--sweep", "iso.object_id=1:4", "--scheduler", address, *ANIM)
    assert code == 0, err
    frames = [pixels(p) for p in sorted(folder.glob("*.png"))]
    assert len(frames) == 4
    for f in frames[1:]:
        np.testing.assert_array_equal(f, frames[0])
    records = [json.loads(Image.open(p).info[RECORD_KEY]) for p in sorted(folder.glob("*.png"))]
    assert [dict(map(tuple, r["overrides"]))["iso.object_id"] for r in records] == [1, 2, 3, 4]


@pytest.mark.parametrize(
    "args,expected",
    [
        (["-o", "x.avi"], "error: -o 'x.avi': unsupported animation output '.avi' (use .gif, .mp4, or a folder ending in /)"),
        (["-o", "x.gif", "--frames", "0"], "error: --frames 0: must be between 1 and 100000"),
        (["-o", "x.gif", "--zoom", "2"], "error: --zoom '2': expected START:END, such as 1:2.5"),
        (["-o", "x.gif", "--sweep", "hatch.offset"], "error: --sweep 'hatch.offset': expected NODE.PARAM=START:END"),
        (["-o", "x.gif", "--sweep", "hatch.ofset=0:3"], "error: {graph}: frame 0 (x.gif/..): node 'hatch' (HatchLayer): unknown parameter 'ofset' (did you mean 'offset'?)"),
    ],
)
def test_animate_option_errors(tmp_path, monkeypatch, args, expected):
    monkeypatch.chdir(tmp_path)
    code, out, err = cli("animate", GRAPH, *args, *ANIM)
    assert code == 2
    assert err.splitlines()[0] == expected.format(graph=GRAPH).replace("x.gif/..", ".x.gif.frames/frame_0000.png")
    assert not any(tmp_path.iterdir())


def test_mp4_without_imageio_ffmpeg_is_one_clear_error(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # as if not installed
    monkeypatch.chdir(tmp_path)
    code, out, err = cli("animate", GRAPH, "-o", "turn.mp4", *ANIM)
    assert code == 2
    assert err == ("error: writing .mp4 needs the imageio-ffmpeg package (pip install 'inkgraph[video]'); "
                   "write a .gif or a frames folder/ instead\n")
    assert not any(tmp_path.iterdir())


# ------------------------------------------------------------- the small parts
def test_frame_overrides_of_each_motion():
    from inkgraph.animate import frame_overrides, parse_sweep

    turn = frame_overrides(4, 30.0, turntable=360.0)
    assert [f["view.azimuth"] for f in turn] == [30.0, 120.0, 210.0, 300.0]  # the loop does not repeat frame 0
    both = frame_overrides(3, 0.0, zoom=(1.0, 2.0, True), sweeps=[parse_sweep("iso.step=1:4"), parse_sweep("hatch.offset=0:-5.0")])
    assert both == [
        {"view.zoom": 1.0, "iso.step": 1, "hatch.offset": 0.0},
        {"view.zoom": 1.5, "iso.step": 2, "hatch.offset": -2.5},  # iso.step 2.5 -> 2: a whole-number sweep stays whole
        {"view.zoom": 2.0, "iso.step": 4, "hatch.offset": -5.0},
    ]
    assert frame_overrides(1, 0.0, zoom=(1.5, 3.0, False)) == [{"view.zoom": 1.5}]


def test_workers_get_one_gpu_each_round_robin():
    from inkgraph.gpu.devices import EGLDevice, device_for_slot, egl_devices, gpu_devices

    devices = [EGLDevice(0, False, "/dev/dri/renderD128"), EGLDevice(1, False, "/dev/dri/renderD129"), EGLDevice(2, True)]
    assert [device_for_slot(s, devices).index for s in range(5)] == [0, 1, 0, 1, 0]
    assert device_for_slot(0, [EGLDevice(0, True)]) is None  # llvmpipe only: EGL's default
    assert str(devices[1]) == "EGL device 1 (GPU /dev/dri/renderD129)"
    # this machine: the list comes from EGL itself, without making a context
    found = egl_devices()
    assert all(isinstance(d, EGLDevice) for d in found)
    assert [d.index for d in found] == list(range(len(found)))
    assert gpu_devices(found) == [d for d in found if not d.software]


def test_image_text_round_trips_in_png_and_tiff(tmp_path):
    from inkgraph.imageio import read_image_text, write_image

    img = np.full((8, 10, 4), 255, np.uint8)
    for name in ("a.png", "a.tif"):
        write_image(tmp_path / name, img, dpi=300, text={RECORD_KEY: '{"key": "abc"}'})
        assert read_image_text(tmp_path / name)[RECORD_KEY] == '{"key": "abc"}'
    (tmp_path / "junk.png").write_bytes(b"not a png")
    assert read_image_text(tmp_path / "junk.png") == {} and read_image_text(tmp_path / "none.png") == {}
