// A job's time series in one shape, filled from live websocket frames or from the stored table.

const AXES = 6;

/** The Eq. 54 disturbance of ``cfg`` at time ``t`` (the truth the observer estimates), (6). */
export function disturbanceAt(cfg, t) {
  const d = cfg.disturbance;
  if (d.kind === "none") return new Array(AXES).fill(0);
  return d.amplitude.map((a, i) => a * Math.sin(d.frequency * t + d.phases[i]));
}

export class Series {
  constructor(cfg) {
    this.cfg = cfg;
    this.clear();
  }

  clear() {
    this.t = []; this.error = []; this.roll = []; this.pitch = []; this.wH = []; this.phase = [];
    this.iterH = []; this.iterS = [];
    this.tau = Array.from({ length: AXES }, () => []);
    this.tauHat = Array.from({ length: AXES }, () => []);
    this.tauD = Array.from({ length: AXES }, () => []);
  }

  /** Append one websocket frame (frames older than the last one are ignored). */
  push(frame) {
    if (this.t.length && frame.t <= this.t[this.t.length - 1]) return;
    this.t.push(frame.t);
    this.error.push(frame.error);
    this.roll.push(frame.eta[3]);
    this.pitch.push(frame.eta[4]);
    this.wH.push(frame.w_H);
    this.phase.push(frame.phase);
    this.iterH.push(frame.iterations.H);
    this.iterS.push(frame.iterations.S);
    const truth = disturbanceAt(this.cfg, frame.t);
    for (let i = 0; i < AXES; i++) {
      this.tau[i].push(frame.tau[i]);
      this.tauHat[i].push(frame.tau_d_hat[i]);
      this.tauD[i].push(truth[i]);
    }
  }

  /** Replace everything by a stored table ({columns, data: {name: [...]}}). */
  load(table) {
    const c = table.data;
    this.t = c.t; this.roll = c.phi; this.pitch = c.theta; this.wH = c.w_H; this.phase = c.phase;
    this.iterH = c.iter_H; this.iterS = c.iter_S;
    this.error = c.t.map((_, k) => Math.hypot(c.x[k] - c.x_d[k], c.y[k] - c.y_d[k], c.z[k] - c.z_d[k]));
    for (let i = 0; i < AXES; i++) {
      this.tau[i] = c[`tau_${i + 1}`];
      this.tauHat[i] = c[`tau_d_hat_${i + 1}`];
      this.tauD[i] = c[`tau_d_${i + 1}`];
    }
  }

  /** Attitude bounds in force at each sample: search bounds in the search phase, docking after. */
  bounds(which) {
    const { search, docking } = this.cfg.constraints;
    return this.phase.map((p) => (p === 0 ? search : docking)[which]);
  }
}
