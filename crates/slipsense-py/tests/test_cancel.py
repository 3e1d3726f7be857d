"""Ctrl-C and progress (issue 11): a long ANN, GBM or RF fit raises KeyboardInterrupt within a
second of SIGINT (the GIL is released, the fit polls the hook); progress(done, total) is called,
and an exception it raises stops the fit and propagates."""

import queue
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import slipsense as ss
from slipsense.sklearn import ANNRegressor, GBMRegressor, RFRegressor

# A fit that would run for minutes: 4000 rows of 20 inputs (seed 1).
# The child installs Python's own SIGINT handler first: a job started in the background by a
# non-interactive shell inherits SIGINT ignored, and Python then keeps it ignored.
CHILD = textwrap.dedent(
    """
    import signal, sys, time, numpy as np
    signal.signal(signal.SIGINT, signal.default_int_handler)
    from slipsense.sklearn import ANNRegressor, GBMRegressor, RFRegressor
    rng = np.random.default_rng(1)
    X = rng.random((4000, 20)); y = X[:, 0] + np.sin(3 * X[:, 1])
    est = {{"ann": ANNRegressor(stepmax=10**9, threshold=1e-300),
            "gbm": GBMRegressor(trees=10**6),
            "rf": RFRegressor(trees=10**5)}}["{model}"]
    print("fitting", flush=True)
    try:
        est.fit(X, y)
    except KeyboardInterrupt:
        print("interrupted", flush=True)
        sys.exit(3)
    print("finished", flush=True)
    """
)


@pytest.mark.parametrize("model", ["ann", "gbm", "rf"])
def test_ctrl_c_interrupts_a_long_fit_within_a_second(model):
    p = subprocess.Popen([sys.executable, "-c", CHILD.format(model=model)], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "fitting"
    time.sleep(1.0)  # well into the fit
    assert p.poll() is None, "the fit ended before the signal"
    sent = time.monotonic()
    p.send_signal(signal.SIGINT)
    lines = queue.Queue()
    threading.Thread(target=lambda: lines.put(p.stdout.readline()), daemon=True).start()
    try:
        line = lines.get(timeout=10)
    except queue.Empty:
        p.kill()
        p.communicate()
        pytest.fail(f"{model}: still fitting 10 s after SIGINT")
    took = time.monotonic() - sent
    p.wait(timeout=30)
    assert line.strip() == "interrupted" and p.returncode == 3
    assert took < 1.0, f"{model}: KeyboardInterrupt {took:.2f} s after SIGINT"


def test_progress_is_called_and_its_exception_stops_the_fit(samples):
    calls = []
    ss.train(samples, model="gbm", trees=300, progress=lambda d, t: calls.append((d, t)))
    assert calls and calls[-1] == (300, 300) and all(t == 300 for _, t in calls)

    class Stop(Exception):
        pass

    def stop(done, total):
        raise Stop(f"{done} of {total}")

    X = np.random.default_rng(2).random((3000, 20))
    t0 = time.monotonic()
    with pytest.raises(Stop):
        # the hook calls progress every 50 ms at most: the first call stops a very long fit
        GBMRegressor(trees=10**6, progress=stop).fit(X, X[:, 0])
    assert time.monotonic() - t0 < 5.0
