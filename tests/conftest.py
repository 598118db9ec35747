"""Shared fixtures: robots are loaded once per session (loading compiles nothing; the
numba kernels are cached on disk after the first run)."""

import numpy as np
import pytest

from cdrm_cosim.families.cdrm import model as cdrm


@pytest.fixture(scope="session", params=["cdrm8", "cdrm16"])
def robot(request):
    """The default 8-DOF robot and a 16-DOF variant (N = 4 and 8 universal joints)."""
    return cdrm.load_robot(request.param)


@pytest.fixture(scope="session")
def cdrm8():
    return cdrm.load_robot("cdrm8")


@pytest.fixture
def rng():
    return np.random.default_rng(20261215)


#: the longest cases (measured with ``--durations``), run with ``python -m pytest -m slow``
#: rather than in the default run, which stays within CI's time; every parametrization of each
SLOW_TESTS = frozenset({
    "tests/test_allocation.py::test_joint_qp_is_the_exact_optimum",
    "tests/test_animation.py::test_an_mp4_decodes_to_the_frames_of_the_gif",
    "tests/test_animation.py::test_animation_frames_colours_poses_and_ghost",
    "tests/test_animation.py::test_fewer_rows_than_frames_and_the_default_output",
    "tests/test_animation.py::test_the_single_draw_tight_save_is_savefigs_image",
    "tests/test_cdpr_levels.py::test_kntu_generic_winch_is_the_kntu_winch",
    "tests/test_cdrm_paper.py::test_report_has_figures_and_the_metrics_table",
    "tests/test_cdrm_plants.py::test_validates_and_simulates",
    "tests/test_cli.py::test_benchmarks_run",
    "tests/test_cli.py::test_inverse_dynamics_is_reproducible",
    "tests/test_cli.py::test_inverse_dynamics_writes_tensions_csv",
    "tests/test_cli.py::test_plot_and_report_refuse_a_directory_that_is_not_a_run",
    "tests/test_cli.py::test_plot_redraws_the_figures_of_a_run",
    "tests/test_damaged_runs.py::test_a_last_row_cut_mid_way_is_left_out_with_a_note",
    "tests/test_figure_properties.py::test_no_title_over_a_legend",
    "tests/test_figures_report.py::test_a_new_report_removes_what_a_killed_drawing_left",
    "tests/test_figures_report.py::test_a_parallel_report_that_fails_while_drawing_leaves_no_figures",
    "tests/test_figures_report.py::test_a_parallel_report_writes_what_a_serial_one_writes",
    "tests/test_figures_report.py::test_every_axis_label_has_a_unit_from_run_json",
    "tests/test_figures_report.py::test_inverse_dynamics_writes_its_figure",
    "tests/test_figures_report.py::test_legends_are_bounded",
    "tests/test_figures_report.py::test_the_two_convergence_times_match_the_report",
    "tests/test_figures_report.py::test_theta_marker_only_on_loops_with_theta",
    "tests/test_fuzz_files.py::test_fuzzed_files_exit_0_or_2_with_one_line_errors",
    "tests/test_hardening_runs.py::test_a_non_finite_value_fails_the_run_naming_block_port_element_and_time",
    "tests/test_hardening_runs.py::test_bad_limits_are_one_line_errors_before_anything_runs",
    "tests/test_hardening_runs.py::test_output_paths_cannot_leave_the_chosen_directory",
    "tests/test_hardening_runs.py::test_rerun_into_a_run_directory_is_refused_unless_force",
    "tests/test_hardening_runs.py::test_results_csv_columns_read_back_exactly_as_run_json_lists_them",
    "tests/test_hardening_runs.py::test_unusable_out_directories_are_one_line_errors",
    "tests/test_kntu_model.py::test_infeasible_null_space_step_is_flagged_with_the_least_worst_violation",
    "tests/test_kntu_plants.py::test_validates_and_simulates",
    "tests/test_lcdr_plants.py::test_validates_and_simulates",
    "tests/test_report_truth.py::test_a_report_over_several_runs_skips_one_without_a_report_table",
    "tests/test_report_truth.py::test_the_rms_error_says_it_is_per_component",
    "tests/test_sweep.py::test_a_sweep_interrupted_by_ctrl_c_resumes_to_the_same_table",
    "tests/test_sweep.py::test_local_cluster_sweep_isolates_a_failing_member",
    "tests/test_sweep.py::test_per_coordinate_errors_and_their_figures",
    "tests/test_sweep.py::test_resume_reruns_only_what_is_not_complete",
    "tests/test_sweep.py::test_sweep_on_a_real_scheduler_and_two_workers",
    "tests/test_workspace.py::test_verdicts_agree_with_linprog_10000",
})


#: whole files of long closed-loop runs, run with ``-m slow`` as well
SLOW_FILES = frozenset({
    "tests/test_figure_properties.py",
    "tests/test_cdpr_workspace_experiments.py",
})


@pytest.hookimpl(tryfirst=True)  # before ``-m 'not slow'`` deselects by marker
def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.nodeid.split("[", 1)[0] in SLOW_TESTS or item.nodeid.split("::", 1)[0] in SLOW_FILES:
            item.add_marker(pytest.mark.slow)
