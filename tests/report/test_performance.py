"""docs/performance.md as uuv bench writes it: the machine named, every figure of the run in a table."""

from app.report.performance import performance_page

FIGURES = {
    "pmpc_step": {
        "daqp": {
            "hmpc": {"median_us": 33.2, "p99_us": 96.0, "mean_iterations": None},
            "smpc": {"median_us": 36.0, "p99_us": 70.1, "mean_iterations": None},
        }
    },
    "runs": {
        "case2/daqp": {
            "status": "succeeded",
            "steps": 3000,
            "wall_time_s": 0.23,
            "real_time_factor": 130.4,
            "build_time_s": 0.1,
            "us_per_step": 76.7,
        },
        "case2/speedup_daqp_over_ipopt": 57.0,
    },
    "workflow": {"case2_fast_path": {"fused_over_step_by_step": 1.97, "fused": {"build_time_s": [0.5, 0.01]}}},
}


def test_the_page_names_the_machine_and_shows_every_figure_of_the_run():
    page = performance_page(FIGURES, {"CPU": "AuthenticAMD AMD EPYC", "cores": "2"}, "uuv bench --quick")
    assert "`uuv bench --quick`" in page and "| CPU | AuthenticAMD AMD EPYC |" in page
    assert "| daqp | 33.2 / 96 | 36 / 70.1 | - | - |" in page
    assert "| case2/daqp | succeeded | 3000 | 0.23 | 130 | 0.1 | 76.7 |" in page
    assert "- case2/speedup_daqp_over_ipopt: 57" in page
    assert "| case2_fast_path.fused_over_step_by_step | 1.97 |" in page
    assert "| case2_fast_path.fused.build_time_s | 0.5, 0.01 |" in page
