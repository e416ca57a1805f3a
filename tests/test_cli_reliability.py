"""Hostile and extreme input to ``mitsuba-algebraic render`` / ``compare`` (issue 13), each run as
its own process: a hang is bounded by the subprocess timeout, a crash shows as a signal exit
status, and every refusal must be a prompt, short error (exit status 2, no traceback) that names
the argument, with nothing written."""
import os
import pathlib
import resource
import signal
import subprocess
import sys
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
TIMEOUT = 240  # seconds per process; a refusal takes ~2 s (interpreter start and imports)

SPHERE_SCENE = """<scene version="3.0.0">
    <integrator type="algebraic_path"><integer name="max_depth" value="2"/></integrator>
    <sensor type="perspective">
        <transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="2"/></sampler>
        <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
    </sensor>
    <shape type="algebraic">
        <string name="equation" value="EQUATION"/>
        <point name="bbox_min" value="-1.5, -1.5, -1.5"/>
        <point name="bbox_max" value="1.5, 1.5, 1.5"/>
    </shape>
    <emitter type="constant"/>
</scene>
"""


def cli(*args, cwd, limit_as=None):
    """Run the CLI in a fresh interpreter; returns the CompletedProcess (text output)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))

    def limits():
        if limit_as is not None:
            resource.setrlimit(resource.RLIMIT_AS, (limit_as, limit_as))

    return subprocess.run([sys.executable, "-m", "mitsuba_algebraic.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=TIMEOUT, preexec_fn=limits, check=False)


@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "sphere.xml"
    path.write_text(SPHERE_SCENE.replace("EQUATION", "x^2 + y^2 + z^2 - 1"))
    return path


def _can_create_in(folder):
    try:
        with open(os.path.join(folder, "x.exr"), "xb"):
            pass
    except OSError:
        return False
    os.unlink(os.path.join(folder, "x.exr"))
    return True


def assert_refused(done, *words):
    assert done.returncode == 2, (done.returncode, done.stderr[-2000:])
    assert "Traceback" not in done.stderr and "error:" in done.stderr
    assert len(done.stderr) < 2000
    for word in words:
        assert word in done.stderr, (word, done.stderr)


@pytest.mark.parametrize("args, words", [
    (["--res", "65536x65536"], ["--res", "memory", "GiB"]),
    (["--seed", "99999999999"], ["--seed", "4294967295"]),
    (["-o", "/sys/x.exr"], ["-o", "/sys"]),
])
def test_bad_arguments_are_refused_before_rendering(args, words, scene, tmp_path):
    """Formerly: a raw ``Tensor(): invalid size specified`` traceback, a ``sample_tea_32()``
    traceback, and a traceback after the whole render (the other bad arguments are checked in
    test_cli.py, in-process)."""
    if args[0] == "-o" and _can_create_in("/sys"):
        pytest.skip("needs a folder where files cannot be created (Linux's /sys)")
    assert_refused(cli("render", str(scene), *args, cwd=tmp_path), *words)
    assert not list(tmp_path.glob("*.exr")) and not list(tmp_path.glob("*.png"))


def test_a_render_that_cannot_fit_is_refused_not_a_segfault(scene, tmp_path):
    """Under an 8 GiB address-space limit, 20000x20000 (a 4.5 GiB float image) used to segfault;
    now the memory needed is estimated before rendering and reported."""
    done = cli("render", str(scene), "--res", "20000x20000", cwd=tmp_path, limit_as=8 << 30)
    assert_refused(done, "--res 20000x20000", "memory", "address-space limit")


def test_a_huge_equation_is_quoted_in_a_short_excerpt(tmp_path):
    """A 10 MB equation: the error (from the parser, through Mitsuba's loader) is cut to a short
    excerpt instead of repeating the input."""
    path = tmp_path / "huge.xml"
    path.write_text(SPHERE_SCENE.replace("EQUATION", "x^2 + y^2 + z^2 - 1" + " + x" * 2_500_000))
    done = cli("render", str(path), "-o", "huge.exr", cwd=tmp_path)
    assert done.returncode == 1 and "cannot load" in done.stderr and len(done.stderr) < 2000


def test_ctrl_c_stops_a_render_at_once(tmp_path):
    """SIGINT during a pass ends the process at the end of that pass (Mitsuba's own handler swallows
    the signal but cancels the integrator, which the CLI checks after each pass), by the signal, with
    no output written."""
    out = tmp_path / "slow.exr"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    command = [sys.executable, "-m", "mitsuba_algebraic.cli", "render", str(ROOT / "scenes" / "figure1.xml"),
               "-o", str(out), "--res", "320x240", "--spp", "256"]
    proc = subprocess.Popen(command, env=env, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    try:
        deadline = time.monotonic() + TIMEOUT
        line = ""
        while "pass 1/" not in line:  # the first pass has run: the second one is in flight
            assert time.monotonic() < deadline and proc.poll() is None, "render ended before a pass was reported"
            line = proc.stderr.readline()
        # Into the second pass (~0.7 s each here); a press in the very first instants of a pass can
        # be lost while Mitsuba swaps its handlers in (measured; see the README).
        time.sleep(0.4)
        start = time.monotonic()
        proc.send_signal(signal.SIGINT)
        status = proc.wait(timeout=30)
        stopped = time.monotonic() - start
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
    assert status == -signal.SIGINT, status
    assert stopped < 5.0, stopped
    assert not out.exists() and not out.with_suffix(".png").exists()
