// A job's time series in one shape, filled from live websocket frames or from the stored table.
// Every value comes from the server (frames or columns); nothing of the model is recomputed here.

const AXES = 6;

export class Series {
  constructor(cfg) {
    this.cfg = cfg;
    this.clear();
  }

  clear() {
    this.t = []; this.error = []; this.roll = []; this.pitch = []; this.psi = []; this.psiPath = [];
    this.wH = []; this.phase = []; this.iterH = []; this.iterS = []; this.solveH = []; this.solveS = [];
    this.position = Array.from({ length: 3 }, () => []); // the true x, y, z
    this.estimate = Array.from({ length: 3 }, () => []); // the navigation's estimate of them (eta_hat)
    this.fixT = []; // the time of the latest USBL fix the estimate took (stored runs only; null live)
    this.nu = Array.from({ length: AXES }, () => []);
    this.tau = Array.from({ length: AXES }, () => []);
    this.tauMin = Array.from({ length: AXES }, () => []); // the envelope of tau over the samples a live frame stands for
    this.tauMax = Array.from({ length: AXES }, () => []);
    this.tauCmd = Array.from({ length: AXES }, () => []);
    this.tauHat = Array.from({ length: AXES }, () => []);
    this.tauD = Array.from({ length: AXES }, () => []);
    this.tauC = Array.from({ length: AXES }, () => []); // the current's effect (stored runs only; null live)
    this.act = {}; // each actuator's state by name (vehicle.actuation: rev/s, rad, N; none under generalized forces)
    this.actLimits = {}; // and its limit, as the frames or the run's metrics say
  }

  /** The fins' names (their states are angles: rudders and stern planes). */
  fins() {
    return Object.keys(this.act).filter((name) => name.startsWith("rudder_") || name.startsWith("stern_"));
  }

  /** Append one websocket frame (frames move forward in time; an older one is ignored). */
  push(frame) {
    if (this.t.length && frame.t <= this.t[this.t.length - 1]) return;
    const put = (array, value) => array.push(value === undefined ? null : value);
    put(this.t, frame.t);
    put(this.error, frame.error);
    put(this.roll, frame.eta[3]);
    put(this.pitch, frame.eta[4]);
    put(this.psi, frame.eta[5]);
    put(this.psiPath, frame.psi_path);
    put(this.wH, frame.w_H);
    put(this.phase, frame.phase);
    put(this.iterH, frame.iterations.H);
    put(this.iterS, frame.iterations.S);
    put(this.solveH, frame.solve_ms ? frame.solve_ms.H : null);
    put(this.solveS, frame.solve_ms ? frame.solve_ms.S : null);
    put(this.fixT, null);
    for (const [name, value] of Object.entries(frame.act || {})) {
      if (!this.act[name]) this.act[name] = this.t.slice(0, -1).map(() => null);
      put(this.act[name], value);
    }
    Object.assign(this.actLimits, frame.act_limits || {});
    for (let j = 0; j < 3; j++) {
      put(this.position[j], frame.eta[j]);
      put(this.estimate[j], frame.eta_hat ? frame.eta_hat[j] : null);
    }
    for (let j = 0; j < AXES; j++) {
      put(this.nu[j], frame.nu[j]);
      put(this.tau[j], frame.tau[j]);
      put(this.tauMin[j], frame.tau_min ? frame.tau_min[j] : null);
      put(this.tauMax[j], frame.tau_max ? frame.tau_max[j] : null);
      put(this.tauCmd[j], frame.tau_cmd ? frame.tau_cmd[j] : null);
      put(this.tauHat[j], frame.tau_d_hat[j]);
      put(this.tauD[j], frame.tau_d[j]);
      put(this.tauC[j], null);
    }
  }

  /** Replace everything by a stored table ({columns, data: {name: [...]}}). */
  load(table) {
    const c = table.data;
    const or = (name) => c[name] || c.t.map(() => null);
    this.t = c.t; this.roll = c.phi; this.pitch = c.theta; this.psi = c.psi; this.psiPath = or("psi_path");
    this.wH = c.w_H; this.phase = c.phase; this.iterH = c.iter_H; this.iterS = c.iter_S;
    this.solveH = or("solve_ms_H"); this.solveS = or("solve_ms_S");
    this.error = c.t.map((_, k) => Math.hypot(c.x[k] - c.x_d[k], c.y[k] - c.y_d[k], c.z[k] - c.z_d[k]));
    this.position = [c.x, c.y, c.z];
    this.estimate = [1, 2, 3].map((j) => or(`eta_hat_${j}`));
    this.fixT = or("usbl_fix_t");
    this.act = Object.fromEntries(Object.keys(c).filter((name) => name.startsWith("act_") && !name.startsWith("act_cmd_"))
      .map((name) => [name.slice(4), c[name]]));
    const NU = ["u", "v", "w", "p", "q", "r"];
    for (let j = 0; j < AXES; j++) {
      this.nu[j] = c[NU[j]];
      this.tau[j] = c[`tau_${j + 1}`];
      this.tauMin[j] = []; this.tauMax[j] = []; // every sample is drawn: the series is its own envelope
      this.tauCmd[j] = or(`tau_cmd_${j + 1}`);
      this.tauHat[j] = c[`tau_d_hat_${j + 1}`];
      this.tauD[j] = c[`tau_d_${j + 1}`];
      this.tauC[j] = or(`tau_c_${j + 1}`);
    }
  }

  /** The navigation's position error ‖p̂ − p‖ per sample (null where there is no estimate). */
  navigationError() {
    return this.t.map((_, k) => {
      const d = [0, 1, 2].map((j) => this.estimate[j][k] - this.position[j][k]);
      return d.some((v) => !Number.isFinite(v)) ? null : Math.hypot(...d);
    });
  }

  /** The rows at which a new USBL fix shows (usbl_fix_t takes a new value; none recorded: empty): the
   * fix's time is ``fixT[k]``, at or just before ``t[k]``. */
  fixRows() {
    return this.fixT.flatMap((v, k) => (v !== null && v !== this.fixT[k - 1] ? [k] : []));
  }

  /** The true lumped disturbance on axis ``j``: τ_d plus the current's effect where the run has one
   * (null: τ_d alone is the truth). */
  lumped(j) {
    if (!this.has(this.tauC[j])) return null;
    return this.tauD[j].map((v, k) => (v === null || this.tauC[j][k] === null ? null : v + this.tauC[j][k]));
  }

  /** Runs of samples [k0, k1] in which axis ``j``'s command went beyond ``limit`` (the plant clipped it). */
  saturatedRuns(j, limit) {
    const runs = [];
    const cmd = this.tauCmd[j];
    for (let k = 0; k < cmd.length; k++) {
      const beyond = cmd[k] !== null && Math.abs(cmd[k]) > limit * (1 + 1e-12);
      const last = runs[runs.length - 1];
      if (beyond && last && last[1] === k - 1) last[1] = k;
      else if (beyond) runs.push([k, k]);
    }
    return runs;
  }

  /** Whether a column holds any value (false for columns an older run did not record). */
  has(values) {
    return values.some((v) => v !== null && v !== undefined);
  }

  /** Attitude bounds in force at each sample: search bounds in the search phase, docking after. */
  bounds(which) {
    const { search, docking } = this.cfg.constraints;
    return this.phase.map((p) => (p === 0 ? search : docking)[which]);
  }
}
