"""A result directory never costs the user a file of theirs (issue 9, "Runs and files", found by a hostile-user
audit): every case through ``python -m cosim run`` in a subprocess, as a user would hit it.

A run replaces its whole ``--out`` (cosim.result_dir); so an existing ``--out`` must be empty or hold a previous
result and nothing else (its ``.cosim-result`` lists the result's files), a link is followed, ``..`` resolved,
the filesystem root refused, the ``DIR.failed`` a failure may go to is checked like ``DIR``, and the parents a
refused run created are removed again.  A library that kills its loader is refused by name (cosim.binary_check)."""

from __future__ import annotations

import random
import zipfile
from pathlib import Path

import pytest

from cosim.result_dir import RESULT_MARKER
from test_run_files import ACTUATOR, assert_one_line_refusal, cosim, metrics
from test_scenario import MINIMAL

SHORT = ["--no-plots", "--set", "duration=0.05", "--set", "window=[0.0, 0.05]"]


@pytest.fixture
def scenario(tmp_path) -> Path:
    p = tmp_path / "sc.toml"
    p.write_text(MINIMAL)
    return p


def test_an_out_holding_the_users_files_is_refused_and_left_as_it_was(tmp_path, scenario):
    out = tmp_path / "mydata"
    (out / "sub").mkdir(parents=True)
    (out / "notes.txt").write_text("precious")
    p = cosim("run", scenario, "--out", out, *SHORT)
    assert_one_line_refusal(p, f"--out {out}", "holds 2 entries that no run wrote (notes.txt, sub)")
    assert sorted(q.name for q in out.iterdir()) == ["notes.txt", "sub"]
    assert (out / "notes.txt").read_text() == "precious"
    # a previous result is replaced, but a file the user added to it is not deleted with it
    out2 = tmp_path / "run"
    assert cosim("run", scenario, "--out", out2, *SHORT).returncode == 0
    assert cosim("run", scenario, "--out", out2, *SHORT).returncode == 0
    (out2 / "my_plot.png").write_bytes(b"mine")
    assert_one_line_refusal(cosim("run", scenario, "--out", out2, *SHORT), "(my_plot.png)")
    assert (out2 / "my_plot.png").read_bytes() == b"mine" and metrics(out2)["status"] == "ok"


def test_a_link_is_followed_and_dotdot_resolved(tmp_path, scenario):
    real = tmp_path / "real"
    real.mkdir()
    link = tmp_path / "link"
    link.symlink_to(real)
    assert cosim("run", scenario, "--out", link, *SHORT).returncode == 0
    assert link.is_symlink() and (real / "metrics.json").is_file()  # the link is kept, the result is in its target
    assert cosim("run", scenario, "--out", link, *SHORT).returncode == 0  # and a rerun replaces it there
    (tmp_path / "sand" / "inner").mkdir(parents=True)
    assert_one_line_refusal(cosim("run", scenario, "--out", tmp_path / "sand" / "inner" / "..", *SHORT),
                            f"--out {tmp_path / 'sand'}", "(inner)")
    empty = tmp_path / "empty"
    (empty / "inner").mkdir(parents=True)
    assert cosim("run", scenario, "--out", empty / "inner" / ".." / "inner", *SHORT).returncode == 0
    assert (empty / "inner" / "metrics.json").is_file()


def test_the_filesystem_root_is_refused(scenario):
    assert_one_line_refusal(cosim("run", scenario, "--out", "/", *SHORT), "--out /", "is the filesystem root")


def test_a_users_file_where_the_failure_would_go_is_refused_and_kept(tmp_path, scenario):
    out = tmp_path / "k"
    assert cosim("run", scenario, "--out", out, *SHORT).returncode == 0
    failed = tmp_path / "k.failed"
    failed.write_text("mine")
    assert_one_line_refusal(cosim("run", scenario, "--out", out, *SHORT, "--set", "x_initial=0.5"),
                            f"{failed}: is a file")
    assert failed.read_text() == "mine" and metrics(out)["status"] == "ok"
    # a directory of the user's by that name is not deleted by a later good run either
    failed.unlink()
    failed.mkdir()
    (failed / "notes.txt").write_text("mine")
    assert_one_line_refusal(cosim("run", scenario, "--out", out, *SHORT), f"{failed}: holds 1 entry")
    assert (failed / "notes.txt").read_text() == "mine"
    # a failure that went there is a result: the next good run removes it
    (failed / "notes.txt").unlink()
    assert cosim("run", scenario, "--out", out, *SHORT, "--set", "x_initial=0.5").returncode == 1
    assert (failed / RESULT_MARKER).is_file() and metrics(failed)["status"] == "failed"
    assert cosim("run", scenario, "--out", out, *SHORT).returncode == 0
    assert not failed.exists()


def test_a_library_that_kills_its_loader_is_refused_and_the_parents_it_would_need_are_not_left(tmp_path, scenario):
    """The actuator's binary with its bytes after the first 8 KiB replaced by random ones: the ELF headers are
    intact, so the size check passes, but loading it crashes (the loader's relocations or the library's
    constructors); the probe in a subprocess reports it."""
    fmu = tmp_path / "corrupt.fmu"
    rng = random.Random(1)
    with zipfile.ZipFile(ACTUATOR) as src, zipfile.ZipFile(fmu, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename.endswith(".so"):
                data = data[:8192] + rng.randbytes(len(data) - 8192)
            dst.writestr(item, data)
    out = tmp_path / "new" / "deeper" / "run"
    p = cosim("run", scenario, "--out", out, *SHORT, "--set", f'plant.fmu="{fmu}"')
    assert_one_line_refusal(p, f"FMU {fmu}", "binaries/linux64/actuator.so does not load")
    assert not (tmp_path / "new").exists()
