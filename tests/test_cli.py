import csv
import json
import subprocess

from app.cli import main
from app.command import uuv_command
from app.report.figures import FIGURES

COLUMNS = (
    "t,x,y,z,phi,theta,psi,u,v,w,p,q,r,x_d,y_d,z_d,"
    + ",".join(f"{prefix}_{i}" for prefix in ("tau", "tau_cmd", "tau_d", "tau_d_hat", "nu_cmd") for i in range(1, 7))
    + ",theta_path,psi_path,w_H,station_distance,phase,iter_H,iter_S,solve_ms_H,solve_ms_S,step_ms,"
    + ",".join(f"eta_hat_{i}" for i in range(1, 7))
    + ","
    + ",".join(f"tau_c_{i}" for i in range(1, 7))
    + ",usbl_fix_t,"
    + ",".join(f"{prefix}_{i}" for prefix in ("v_c_hat", "nav_sigma") for i in range(1, 4))
).split(",")


def test_run_writes_every_promised_file(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["run", "case2", "--set", "duration=0.5", "--solver", "qpoases", "--out", str(out), "--quiet"])
    assert code == 0, capsys.readouterr().err
    with open(out / "timeseries.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0] == COLUMNS
    assert len(rows) == 51, "one row per sample"
    metrics = json.loads((out / "metrics.json").read_text())
    for key in (
        "settling_time_s",
        "rms_error_after_settling_m",
        "max_error_after_settling_m",
        "phases",
        "iterations",
        "solve_time_ms",
        "observer_rms_error",
        "transition_duration_s",
        "infeasible_events",
        "tau_peak",
        "saturation_fraction",
        "median_surge_after_mps",
        "build_time_s",
        "wall_time_s",
        "real_time_factor",
    ):
        assert key in metrics, key
    assert set(metrics["phases"]) == {"search", "transition", "docking"}
    assert metrics["iterations"]["S"]["count"] == 50, "qpoases reports iteration counts"
    config = json.loads((out / "config.json").read_text())
    assert config["config"]["duration"] == 0.5 and config["config"]["solver"]["name"] == "qpoases"
    assert config["version"]
    assert (out / "timeseries.parquet").stat().st_size > 0
    figures = sorted(p.name for p in (out / "figures").iterdir())
    assert figures == sorted(f"{name}.png" for name in FIGURES), figures


def test_bad_input_is_a_clear_error_and_nonzero_exit(tmp_path, capsys):
    assert main(["run", "case2", "--set", "pmpc.Np=500", "--out", str(tmp_path)]) == 2
    assert "pmpc.Np: Input should be less than or equal to 200" in capsys.readouterr().err
    assert main(["run", "nowhere", "--out", str(tmp_path)]) == 2
    assert "neither a preset" in capsys.readouterr().err
    assert main(["run", "case2", "--set", "Np", "--out", str(tmp_path)]) == 2
    assert "expected KEY=VALUE" in capsys.readouterr().err
    assert main(["run", "case2", "--set", "disturbance.phases[6]=0.3", "--out", str(tmp_path)]) == 2
    assert (
        "disturbance.phases[6]: index 6 is out of range: 'disturbance.phases' has 6 entries" in capsys.readouterr().err
    )
    assert main(["run", "case2", "--set", "pmpc.Np[0]=3", "--out", str(tmp_path)]) == 2
    assert "pmpc.Np[0]: 'pmpc.Np' is not a vector" in capsys.readouterr().err
    assert not any(tmp_path.iterdir()), "a refused run writes nothing"


def test_presets_command(capsys):
    assert main(["presets"]) == 0
    out = capsys.readouterr().out
    assert "case2-literal" in out and "Eq. 57" in out


def test_run_prints_only_its_json_summary_on_stdout(tmp_path):
    """qpOASES prints a licence banner from C on its first solve: it goes to stderr, so that stdout
    parses as the run's JSON summary (``uuv run ... | jq``)."""
    command = [*uuv_command(), "run", "case2", "--set", "duration=0.2", "--solver", "qpoases", "--no-figures"]
    done = subprocess.run(
        [*command, "--quiet", "--out", str(tmp_path / "run")], capture_output=True, text=True, timeout=300, check=False
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["status"] == "succeeded", done.stdout
    assert "qpOASES" in done.stderr, "the banner still reaches the user, on stderr"
