"""slipsense from Python, quickstart (issue 11): simulate a campaign, pre-process it, look at a
revolution, train, evaluate, plot the estimate against the measured slip, and feed a recording
to the online estimator. The same steps as examples/quickstart.ipynb (made from this file by
examples/make_notebook.py). Run: python examples/quickstart.py [OUT_DIR]"""

# %% [markdown]
# # slipsense quickstart
# Slip ratio from an in-tire accelerometer (Xu et al.), from Python. Every random choice comes
# from the seed printed below.

# %%
import sys
import time
from pathlib import Path

import matplotlib

if "ipykernel" not in sys.modules:  # a script draws to files; a notebook shows its figures inline
    matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import slipsense as ss
from slipsense.sklearn import nrms

out = Path(sys.argv[1] if len(sys.argv) > 1 and "ipykernel" not in sys.modules else "out/quickstart")
out.mkdir(parents=True, exist_ok=True)
seed = ss.DEFAULT_SEED
print("slipsense", ss.__version__, "seed", seed)

# %% [markdown]
# ## Simulate the paper's campaign (Table I: 18 runs on the flat-belt rig)

# %%
t0 = time.perf_counter()
sim = ss.simulate("paper", out=out / "campaign", seed=seed)
print(sim, f"in {time.perf_counter() - t0:.1f} s")
sim.manifest.head()

# %% [markdown]
# ## Pre-process: one row per revolution, the columns of samples.csv

# %%
samples = ss.preprocess(out / "campaign")
print(samples.attrs["summary"])
samples[["run", "dataset", "revolution", "t_s", "omega_rad_s", "slip", "az_00", "az_10"]].head()

# %% [markdown]
# ## Look at one revolution: the raw radial acceleration and the 20 sampled window values

# %%
rec = ss.read_recording(sim.recordings()[0])
row = samples[samples["run"] == rec.name].iloc[10]
period = 2 * np.pi / row["omega_rad_s"]
near = np.abs(rec.t_s - row["t_s"]) < period / 2
fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.5))
a.plot(rec.t_s[near], rec.az_g[near], lw=0.6)
a.axvline(row["t_s"], color="k", ls=":")
a.set(xlabel="t (s)", ylabel="a_z (g)", title=f"{rec.name}, revolution {row['revolution']}")
b.plot(np.linspace(-35, 35, 20), row[[f"az_{k:02d}" for k in range(20)]].to_numpy(float), "o-")
b.set(xlabel="angle from the contact patch centre (deg)", ylabel="a_z (g)", title="window (filtered)")
fig.tight_layout()
fig.savefig(out / "revolution.png", dpi=90)

# %% [markdown]
# ## Train a GBM on 70 % of the revolutions and predict the rest

# %%
rng = np.random.default_rng(seed)
test = rng.random(len(samples)) < 0.3
train, held = samples[~test], samples[test]
train.attrs.update(samples.attrs)
held.attrs.update(samples.attrs)
t0 = time.perf_counter()
model = ss.train(train, model="gbm", inputs="az", seed=seed)
print(model, f"in {time.perf_counter() - t0:.1f} s")
pred = model.predict(held)
print(f"NRMS on the held-out revolutions: {nrms(held['slip'], pred):.2f} %")
model.save(out / "gbm.json")

# %% [markdown]
# ## Evaluate: the paper's Table II protocol for the GBM on a_z

# %%
table = ss.evaluate(samples, protocol="table2", regressors=["gbm"], inputs=["az"], seed=seed)
table[["dataset", "inputs", "regressor", "nrms_pct"]]

# %% [markdown]
# ## The estimate against the measured slip

# %%
fig, ax = plt.subplots(figsize=(5, 4))
ax.scatter(held["slip"], pred, s=6)
lim = [held["slip"].min(), held["slip"].max()]
ax.plot(lim, lim, "k:")
ax.set(xlabel="measured slip", ylabel="estimated slip", title="GBM, a_z, held-out revolutions")
fig.tight_layout()
fig.savefig(out / "estimate.png", dpi=90)

# %% [markdown]
# ## Online: feed a recording block by block, one estimate per revolution

# %%
online = ss.OnlineEstimator(model, run=rec.name)
rows = []
for a in range(0, len(rec), 5000):  # half-second blocks at 10 kHz
    s = slice(a, a + 5000)
    rows += online.push(t_s=rec.t_s[s], az_g=rec.az_g[s], ax_g=rec.ax_g[s], ay_g=rec.ay_g[s], angle_deg=rec.angle_deg[s])
rows += online.finish()
print(len(rows), "online estimates; first:", rows[0])
