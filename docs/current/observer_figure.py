"""docs/current/observer.png: the FTRBFDO's estimate against the current's effect on case2.

Run from the repository root: ``.venv/bin/python docs/current/observer_figure.py``. case2 in a
0.2 m/s current flowing along y (across the search sinusoid's surge), the Eq. 54 disturbance off;
the effect is ``M`` times the change of ``nu_dot`` the current causes (app.sim.model.current_effect),
what the observer, which knows only the still-water model, has to absorb.
"""

from pathlib import Path

import casadi as ca
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from app.config.loader import load_config
from app.sim.model import current_effect, current_velocity
from app.sim.params import VEHICLES
from app.simulate import simulate

SPEED, HEADING = 0.2, np.pi / 2

cfg = load_config("case2", {"current.speed": SPEED, "current.heading": HEADING, "disturbance.kind": "none"})
result = simulate(cfg)
x = ca.SX.sym("x", 12)
effect_fn = ca.Function(
    "effect", [x], [current_effect(VEHICLES[cfg.vehicle.params], x, current_velocity(SPEED, HEADING))]
)
log = result.log
effect = np.asarray(effect_fn.map(log.n)(log.x.T)).T
fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
for ax, axis, label in zip(axes, (0, 1, 5), ("surge X (N)", "sway Y (N)", "yaw N (N m)"), strict=True):
    ax.plot(log.t, effect[:, axis], label="current's effect (truth)", color="black", lw=1.2)
    ax.plot(log.t, log.tau_d_hat[:, axis], label="observer estimate tau_d_hat", color="tab:orange", lw=1.0, ls="--")
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)
axes[0].legend(loc="upper right")
axes[0].set_title("case2, 0.2 m/s current along y, no other disturbance: the FTRBFDO absorbs the current")
axes[-1].set_xlabel("t (s)")
fig.tight_layout()
out = Path(__file__).with_name("observer.png")
fig.savefig(out, dpi=110)
after = slice(500, log.n)
error = log.tau_d_hat[after] - effect[after]
print(
    f"{out}: after 5 s, effect {np.sqrt((effect[after] ** 2).sum(1).mean()):.1f} N rms, "
    f"estimate error {np.sqrt((error**2).sum(1).mean()):.1f} N rms"
)
