"""Rendering on shared machines and from shared files, safely (issue 21): batches over
TLS to a cluster on loopback, clients without the cluster's certificate refused,
manifests whose outputs stay in their folder, graphs that cannot name Python code,
and jobs that reach the workers as plain data.

Only 127.0.0.1 is ever connected to; other addresses appear only where nothing
connects (the warning of a plain tcp:// address is checked before any connection).
"""
from __future__ import annotations

import datetime
import io
import json
import os
import pickle
import warnings
from pathlib import Path

import numpy as np
import pytest

from inkgraph.errors import GraphError, InkgraphWarning, ParamError
from inkgraph.manifest import check_manifest

from test_batch import CHEAP, GRAPH, cli, loopback_cluster, pixels, reference, write_manifest


# ------------------------------------------------------------- certificates
def _certificate(folder: Path, name: str, issuer=None):
    """A key and a certificate for ``name``, signed by ``issuer`` (a (cert, key) pair),
    or self-signed as a certificate authority when there is none."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    key = ec.generate_private_key(ec.SECP256R1())
    subject = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, name)])
    now = datetime.datetime.now(datetime.timezone.utc)
    signer_cert, signer_key = issuer if issuer else (None, key)
    cert = (
        x509.CertificateBuilder()
        .subject_name(subject)
        .issuer_name(signer_cert.subject if signer_cert else subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=1))
        .add_extension(x509.BasicConstraints(ca=issuer is None, path_length=None), critical=True)
        .sign(signer_key, hashes.SHA256())
    )
    crt, pem = folder / f"{name}.crt", folder / f"{name}.key"
    crt.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    pem.write_bytes(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()))
    return cert, key, crt, pem


@pytest.fixture(scope="module")
def certs(tmp_path_factory) -> dict[str, Path]:
    """The lab's CA and one certificate it signed (for the scheduler, the workers and
    the lab's clients), and an outsider's self-signed certificate."""
    folder = tmp_path_factory.mktemp("certs")
    ca_cert, ca_key, ca, _ = _certificate(folder, "lab-ca")
    _, _, node_crt, node_key = _certificate(folder, "lab-node", issuer=(ca_cert, ca_key))
    _, _, out_crt, out_key = _certificate(folder, "outsider")
    return {"ca": ca, "cert": node_crt, "key": node_key, "outsider_cert": out_crt, "outsider_key": out_key}


def tls_args(certs: dict[str, Path]) -> list[str]:
    return ["--tls-ca-file", certs["ca"], "--tls-cert", certs["cert"], "--tls-key", certs["key"]]


@pytest.fixture(scope="module")
def tls_cluster(certs, tmp_path_factory):
    """`dask scheduler` and one `dask worker` over TLS, as docs/batch.md starts them,
    on 127.0.0.1 only (their HTTP endpoints too)."""
    from distributed import Security

    security = Security(tls_ca_file=str(certs["ca"]), tls_client_cert=str(certs["cert"]), tls_client_key=str(certs["key"]), require_encryption=True)
    with loopback_cluster(tmp_path_factory.mktemp("tls_cluster"), "tls", [str(a) for a in tls_args(certs)], security) as cluster:
        yield cluster


def files_under(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


# --------------------------------------------------------------------- TLS
def test_a_batch_over_tls_renders_and_resumes(tls_cluster, certs, tmp_path, gl):
    address, worker = tls_cluster
    assert worker.startswith("tls://127.0.0.1:")
    shared = tmp_path / "shared"  # the manifest's folder is read only to this user: outputs go to --out-dir
    jobs = [{"output": "figs/left.png", "set": {"view.azimuth": 0}}]
    manifest = write_manifest(shared, jobs)
    out = tmp_path / "mine"
    code, stdout, err = cli("batch", manifest, "--scheduler", address, *tls_args(certs), "--out-dir", out)
    assert code == 0, err
    assert err == ""  # no warning: the connection is encrypted
    assert "1 jobs: 1 rendered, 0 skipped (up to date), 0 failed in " in stdout
    assert f"on the cluster at {address} (1 worker)" in stdout
    np.testing.assert_array_equal(pixels(out / "figs/left.png"), reference(jobs[0]["set"]))
    assert files_under(shared) == {"manifest.json"}  # nothing beside the manifest: the log is in --out-dir too
    assert f" on {worker} ran " in (out / "manifest.log").read_text()

    # resume, with the TLS files from Dask's configuration as a site sets them up
    import dask

    jobs.append({"output": "figs/back.png", "set": {"view.azimuth": 90}})
    write_manifest(shared, jobs)
    stamp = (out / "figs/left.png").stat().st_mtime_ns
    config = {"distributed.comm.tls.ca-file": str(certs["ca"]), "distributed.comm.tls.client.cert": str(certs["cert"]),
              "distributed.comm.tls.client.key": str(certs["key"])}
    with dask.config.set(config):
        code, stdout, err = cli("batch", manifest, "--scheduler", address, "--out-dir", out)
    assert code == 0, err
    assert "2 jobs: 1 rendered, 1 skipped (up to date), 0 failed in " in stdout
    assert (out / "figs/left.png").stat().st_mtime_ns == stamp
    np.testing.assert_array_equal(pixels(out / "figs/back.png"), reference(jobs[1]["set"]))


def test_animate_over_tls(tls_cluster, certs, tmp_path):
    address, _ = tls_cluster
    frames = tmp_path / "frames"
    sets = [a for k, v in CHEAP.items() for a in ("--set", f"{k}={v}")]
    code, stdout, err = cli("animate", GRAPH, "-o", f"{frames}/", "--frames", "2", "--size", "32x32", "--ssaa", "1", *sets,
                            "--scheduler", address, *tls_args(certs))
    assert code == 0, err
    assert stdout.splitlines()[-1] == f"wrote 2 frames to {frames}/"
    assert sorted(p.name for p in frames.glob("*.png")) == ["frame_0000.png", "frame_0001.png"]


def test_clients_without_the_clusters_certificate_are_refused(tls_cluster, certs, tmp_path):
    address, _ = tls_cluster
    manifest = write_manifest(tmp_path, [{"output": "figs/a.png"}])
    # no certificate at all: refused here, before connecting
    code, out, err = cli("batch", manifest, "--scheduler", address)
    assert code == 2 and out == ""
    assert err == (f"error: --scheduler '{address}': TLS needs --tls-ca-file (or distributed.comm.tls.ca-file in Dask's configuration) "
                   "and --tls-cert (or distributed.comm.tls.client.cert in Dask's configuration)\n")
    # an outsider's certificate, trusting the lab's CA: the scheduler refuses the handshake
    code, out, err = cli("batch", manifest, "--scheduler", address, "--tls-ca-file", certs["ca"],
                         "--tls-cert", certs["outsider_cert"], "--tls-key", certs["outsider_key"])
    assert code == 2 and out == ""
    assert len(err.splitlines()) == 1
    assert err.startswith(f"error: --scheduler '{address}': the TLS handshake failed: the scheduler refused this client's certificate "
                          "(is it signed by the cluster's CA?) (")
    # the lab's certificate, but not trusting the lab's CA (the scheduler is not who it should be)
    code, _, err = cli("batch", manifest, "--scheduler", address, "--tls-ca-file", certs["outsider_cert"],
                       "--tls-cert", certs["cert"], "--tls-key", certs["key"])
    assert code == 2 and len(err.splitlines()) == 1
    assert err.startswith(f"error: --scheduler '{address}': the TLS handshake failed: the scheduler's certificate is not signed by "
                          "the CA of --tls-ca-file (")
    # plain TCP to the TLS port
    plain = address.replace("tls://", "tcp://")
    code, _, err = cli("batch", manifest, "--scheduler", plain)
    assert code == 2
    assert len(err.splitlines()) == 1 and err.startswith(f"error: --scheduler '{plain}': the scheduler closed the connection (does it want tls://?)")
    assert not (tmp_path / "figs").exists()


def test_the_local_cluster_listens_on_loopback_only():
    import psutil

    from inkgraph.batch import _open_client

    with _open_client(1, None, 1) as (client, where):
        assert where == "a local cluster of 1 worker"
        me = psutil.Process()
        listening = [(p.pid, c.laddr) for p in [me, *me.children(recursive=True)]
                     for c in p.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
        assert client.scheduler.address.startswith("tcp://127.0.0.1:")
        (worker,) = client.scheduler_info()["workers"]
        assert worker.startswith("tcp://127.0.0.1:")
    assert len({pid for pid, _ in listening}) >= 2  # this process (the scheduler) and the worker's
    assert [a for _, a in listening if a.ip != "127.0.0.1"] == []


def test_plain_tcp_to_another_machine_warns_once(tmp_path):
    # the bad row stops the batch before it connects: nothing reaches 10.0.0.5
    manifest = write_manifest(tmp_path, [{"output": "a.png", "set": {"hatc.spacing": 9}}])
    code, out, err = cli("batch", manifest, "--scheduler", "tcp://10.0.0.5:8786")
    assert code == 2
    assert err.splitlines() == [
        "warning: --scheduler 'tcp://10.0.0.5:8786': plain TCP is neither encrypted nor authenticated, so anyone who can reach "
        "the scheduler can run code on its workers; use tls:// with certificates (docs/batch.md)",
        f"error: {manifest}: job 1 (a.png): set 'hatc.spacing': no node 'hatc' (did you mean 'hatch'?)",
    ]
    from inkgraph.batch import cluster_security

    for address in ("tcp://127.0.0.1:8786", "tcp://localhost:8786", "tcp://[::1]:8786", "tcp://127.0.0.2:1"):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            cluster_security(address)  # loopback: no warning
    for address in ("tcp://10.0.0.5:8786", "tcp://render-01.lab:8786", "ucx://10.0.0.5:13337"):
        with pytest.warns(InkgraphWarning, match="neither encrypted nor authenticated"):
            cluster_security(address)


@pytest.mark.parametrize("kind", ["tls option without a scheduler", "tls option with tcp", "missing file", "key of another certificate",
                                  "config requires encryption", "config file missing"])
def test_tls_settings_are_checked_before_anything_runs(kind, certs, tmp_path):
    import dask

    from inkgraph.batch import cluster_security

    address = "tls://127.0.0.1:9"  # nothing listens there, and nothing connects: the settings fail first
    config, kw = {}, {"ca_file": str(certs["ca"]), "cert": str(certs["cert"]), "key": str(certs["key"])}
    expected = {
        "tls option without a scheduler": "--tls-ca-file: only with --scheduler tls://HOST:PORT (the local cluster stays on 127.0.0.1)",
        "tls option with tcp": "--tls-ca-file: only with a tls:// scheduler, not 'tcp://127.0.0.1:9'",
        "missing file": f"--tls-cert '{tmp_path}/none.crt': no such file",
        "key of another certificate": f"--scheduler '{address}': cannot load the TLS files (--tls-ca-file '{certs['ca']}', "
                                      f"--tls-cert '{certs['cert']}', --tls-key '{certs['outsider_key']}'): ",
        "config requires encryption": "--scheduler 'tcp://127.0.0.1:9': Dask's configuration requires encryption "
                                      "(distributed.comm.require-encryption); use a tls:// address",
        "config file missing": f"distributed.comm.tls.ca-file (Dask's configuration) '{tmp_path}/gone.crt': no such file",
    }[kind]
    if kind == "tls option without a scheduler":
        address = None
    elif kind == "tls option with tcp":
        address = "tcp://127.0.0.1:9"
    elif kind == "missing file":
        kw["cert"] = str(tmp_path / "none.crt")
    elif kind == "key of another certificate":
        kw["key"] = str(certs["outsider_key"])
    elif kind == "config requires encryption":
        address, kw, config = "tcp://127.0.0.1:9", {}, {"distributed.comm.require-encryption": True}
    elif kind == "config file missing":
        kw.pop("ca_file")
        config = {"distributed.comm.tls.ca-file": str(tmp_path / "gone.crt")}
    with dask.config.set(config), pytest.raises(ParamError) as e:
        cluster_security(address, **kw)
    assert str(e.value).startswith(expected), str(e.value)
    assert "\n" not in str(e.value)


# --------------------------------------------------- manifests stay in their folder
ESCAPES = ["dotdot", "absolute", "home", "symlinked folder", "symlinked file", "dotdot after a link"]


@pytest.mark.parametrize("kind", ESCAPES)
def test_outputs_that_leave_the_manifests_folder_are_refused(kind, tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path / "home"))  # '~' is a folder of the test's, should the refusal ever fail
    folder, elsewhere = tmp_path / "shared", tmp_path / "elsewhere"
    folder.mkdir()
    elsewhere.mkdir()
    output = {
        "dotdot": "figs/../../elsewhere/a.png",
        "absolute": str(elsewhere / "a.png"),
        "home": "~/a.png",
        "symlinked folder": "figs/a.png",
        "symlinked file": "a.png",
        "dotdot after a link": "inside/../a.png",
    }[kind]
    if kind == "symlinked folder":
        (folder / "figs").symlink_to(elsewhere)
    elif kind == "symlinked file":
        (folder / "a.png").symlink_to(elsewhere / "a.png")  # dangling: writing would make it
    elif kind == "dotdot after a link":
        (elsewhere / "deep").mkdir()
        (folder / "inside").symlink_to(elsewhere / "deep")  # 'inside/..' is elsewhere, not the manifest's folder
    manifest = write_manifest(folder, [{"output": "fine.png"}, {"output": output}])
    before_here, before_there = files_under(folder), files_under(elsewhere)
    code, out, err = cli("batch", manifest, "--workers", "1")
    assert code == 2 and out == ""
    where = f"error: {manifest}: job 2 ({output}): output {output!r}"
    hint = "(--allow-outside lets a manifest write anywhere)"
    expected = {
        "dotdot": f"{where} leads out of the manifest's folder '{folder}' through '..' {hint}",
        "absolute": f"{where} is an absolute path; a manifest's outputs stay in the manifest's folder '{folder}' {hint}",
        "home": f"{where} is a path in a home folder; a manifest's outputs stay in the manifest's folder '{folder}' {hint}",
        "symlinked folder": f"{where} goes through the symbolic link '{folder}/figs' to '{elsewhere}', outside the manifest's folder '{folder}' {hint}",
        "symlinked file": f"{where} goes through the symbolic link '{folder}/a.png' to '{elsewhere}/a.png', outside the manifest's folder '{folder}' {hint}",
        "dotdot after a link": f"{where} goes through the symbolic link '{folder}/inside' to '{elsewhere}/deep', outside the manifest's folder '{folder}' {hint}",
    }[kind]
    assert err.splitlines() == [expected]
    # nothing ran and nothing was written, not even the good job or the log
    assert files_under(folder) == before_here and files_under(elsewhere) == before_there
    # --allow-outside: the manifest's author may write there after all
    jobs = check_manifest(manifest, allow_outside=True)
    assert jobs[1].output == str((folder / Path(output).expanduser()).resolve())


def test_a_csv_manifests_outputs_are_confined_too(tmp_path):
    folder, elsewhere = tmp_path / "shared", tmp_path / "elsewhere"
    folder.mkdir()
    graph = os.path.relpath(GRAPH, folder)
    (folder / "jobs.csv").write_text(f"graph,output\n{graph},ok.png\n{graph},../elsewhere/up.png\n{graph},{elsewhere}/abs.png\n")
    code, out, err = cli("batch", folder / "jobs.csv", "--workers", "1")
    assert code == 2 and out == ""
    m, hint = folder / "jobs.csv", "(--allow-outside lets a manifest write anywhere)"
    assert err.splitlines() == [
        f"error: {m}: row 2 (line 3) (../elsewhere/up.png): output '../elsewhere/up.png' leads out of the manifest's folder "
        f"'{folder}' through '..' {hint}",
        f"error: {m}: row 3 (line 4) ({elsewhere}/abs.png): output '{elsewhere}/abs.png' is an absolute path; a manifest's outputs "
        f"stay in the manifest's folder '{folder}' {hint}",
    ]
    assert files_under(tmp_path) == {"shared", "shared/jobs.csv"}


def test_out_dir_confines_outputs_instead_of_the_manifests_folder(tmp_path):
    manifest = write_manifest(tmp_path / "shared", [{"output": "figs/a.png"}, {"output": "b.png"}])
    out = tmp_path / "mine"
    jobs = check_manifest(manifest, out_dir=out)
    assert [j.output for j in jobs] == [str(out / "figs/a.png"), str(out / "b.png")]
    manifest = write_manifest(tmp_path / "shared", [{"output": "../shared/a.png"}])
    with pytest.raises(GraphError) as e:
        check_manifest(manifest, out_dir=out)
    assert e.value.lines() == [f"{manifest}: job 1 (../shared/a.png): output '../shared/a.png' leads out of --out-dir '{out}' through '..' "
                               "(--allow-outside lets a manifest write anywhere)"]
    assert not out.exists()


def test_outputs_inside_the_folder_through_links_and_dots_are_fine(tmp_path):
    folder = tmp_path / "shared"
    (folder / "figs").mkdir(parents=True)
    (folder / "latest").symlink_to(folder / "figs")
    manifest = write_manifest(folder, [{"output": "figs/../a.png"}, {"output": "latest/b.png"}, {"output": "new/deeper/c.png"}])
    jobs = check_manifest(manifest)
    assert [j.output for j in jobs] == [str(folder / "a.png"), str(folder / "figs/b.png"), str(folder / "new/deeper/c.png")]


# ------------------------------------------------- files that cannot run code
@pytest.mark.parametrize("node_type", ["os.system", "builtins.eval", "subprocess.Popen", "inkgraph.cli.main"])
def test_a_node_type_naming_python_is_an_unknown_type(node_type, tmp_path):
    marker = tmp_path / "ran"
    doc = json.loads(GRAPH.read_text())
    doc["nodes"].append({"id": "evil", "type": node_type, "params": {"command": f"touch {marker}", "source": f"open({str(marker)!r}, 'w')"}})
    path = tmp_path / "evil.json"
    path.write_text(json.dumps(doc))
    code, out, err = cli("validate", path)
    assert code == 2 and out == ""
    assert err == f"error: node 'evil': unknown node type {node_type!r}\n"
    # the same graph in a batch: refused while planning, before any job runs
    manifest = write_manifest(tmp_path / "batch", [{"output": "a.png"}], graph=path)
    code, out, err = cli("batch", manifest, "--workers", "1")
    assert code == 2 and out == ""
    assert err == f"error: {manifest}: job 1 (a.png): node 'evil': unknown node type {node_type!r}\n"
    assert not marker.exists() and not (tmp_path / "batch/a.png").exists()


class _EvilPickle:
    """Unpickling this runs ``open(marker, 'w')``: a loader that unpickles leaves the marker."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (open, (str(self.marker), "w"))


@pytest.mark.parametrize("suffix", [".nii", ".nii.gz", ".npy", ".pkl"])
def test_a_pickle_as_data_is_never_unpickled(suffix, tmp_path):
    marker = tmp_path / "unpickled"
    scan = tmp_path / f"scan{suffix}"
    scan.write_bytes(pickle.dumps(_EvilPickle(marker)))
    assert not marker.exists()
    code, out, err = cli("render", GRAPH, "-o", tmp_path / "out.png", "--size", "32x32", "--ssaa", "1", "--set", f"t1.path={scan}")
    assert code == 2 and out == ""
    assert len(err.splitlines()) == 1 and str(scan) in err
    assert not marker.exists() and not (tmp_path / "out.png").exists()


class _PlainData(pickle.Unpickler):
    """Unpickles only what a job and its result may hold: inkgraph's Job and JobResult
    and the builtin containers (anything else is a class the worker would import)."""

    def find_class(self, module, name):
        if (module, name) in (("inkgraph.manifest", "Job"), ("inkgraph.batch", "JobResult")):
            return super().find_class(module, name)
        raise pickle.UnpicklingError(f"{module}.{name}")


def test_jobs_and_results_reach_the_workers_as_plain_data(tmp_path):
    """dask pickles a task's arguments and result; what a manifest puts in a job is
    JSON data (overrides, paths, frame), so its pickle names no class but Job."""
    from inkgraph.batch import JobResult

    (tmp_path / "jobs.csv").write_text(
        "output,view.azimuth,hatch.directions,t1.path,set\n"
        'a.png,30,"[[0,0,1]]",scans/s01.nii.gz,"iso.step=2;composite.style=""print"""\n'
    )
    (job,) = check_manifest(tmp_path / "jobs.csv", graph=GRAPH)
    assert dict(job.overrides)["hatch.directions"] == [[0, 0, 1]]
    restored = _PlainData(io.BytesIO(pickle.dumps(job))).load()
    assert restored == job and restored.record == job.record
    result = JobResult(1, "failed", 0.5, "tls://127.0.0.1:1", errors=["a.png: no such file"], warnings=["w"], ran=["iso"], renderer="llvmpipe")
    assert _PlainData(io.BytesIO(pickle.dumps(result))).load() == result
