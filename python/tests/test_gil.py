"""Renders and traces release the GIL: a Python thread keeps running during them."""

import threading
import time

import prism
from conftest import SCENES


def test_a_thread_runs_while_a_render_runs(gpu):
    scene = prism.load(SCENES / "minimal.toml")
    scene.render(spp=1, width=8, height=8)  # pipelines compiled: the render below renders
    ticks, stop = [], threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    thread = threading.Thread(target=count)
    thread.start()
    while not ticks:
        time.sleep(0.001)
    start = time.perf_counter()
    _, stats = scene.render(spp=256, width=128, height=128, seed=3)
    end = time.perf_counter()
    stop.set()
    thread.join()
    assert end - start > 0.3, "the render is too short to tell"
    # Ticks well inside the render, away from its start and end: with the GIL held for
    # the whole render there are none (the thread cannot run a bytecode).
    inside = [t for t in ticks if start + 0.1 < t < end - 0.1]
    # A free thread ticks about once a millisecond (less while lavapipe's threads share
    # the cores): 10 is far below what it manages and far above 0.
    assert len(inside) >= 10, (len(inside), end - start)


def test_ctrl_c_stops_a_render(gpu):
    """SIGINT during a render raises KeyboardInterrupt after the current pass, instead of
    waiting for the whole render (which would take minutes here)."""
    import signal
    import subprocess
    import sys

    # The child takes Python's own Ctrl-C handler even where this test runs with SIGINT
    # ignored (a shell's background job), which the child would otherwise inherit.
    code = (
        "import signal\n"
        "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
        "import prism, sys, time\n"
        f"scene = prism.load({str(SCENES / 'minimal.toml')!r})\n"
        "scene.render(spp=1, width=8, height=8)\n"
        "print('rendering', flush=True)\n"
        "scene.render(spp=65536, width=256, height=256)\n"
    )
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    assert child.stdout.readline() == "rendering\n"
    time.sleep(0.5)
    sent = time.perf_counter()
    child.send_signal(signal.SIGINT)
    try:
        _, stderr = child.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        # Not left rendering for minutes after the test.
        child.kill()
        child.communicate()
        raise
    assert "KeyboardInterrupt" in stderr, stderr
    # A pass is sized to about 0.1 s; the rest is the readback and exit.
    assert time.perf_counter() - sent < 10
