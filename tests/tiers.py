"""The two tiers of the suite: what ``python -m pytest -m "not slow"`` leaves out.

The fast tier is for a developer's edit-test loop (under 3 minutes on 2 cores): it builds no
C++ program of the harness (the compiled loop, the Pinocchio reference), cross-compiles
nothing, and still proves every law exact once (:data:`EXACTNESS`).  The full suite (CI) runs
everything.  Besides the tests marked ``@pytest.mark.slow`` in place, conftest marks slow:

* every test of :data:`SLOW_MODULES` (they build or run the harness's C++ programs, the
  Cortex-M4F toolchain or the emulator);
* the tests of :data:`NEEDS_CPP`, which build such a program through a fixture;
* the tests of :data:`SLOW`, each measured above 3 s (wall time of call and setup, on the
  2-core machine with the suite's two workers busy; the number beside each), apart from the
  exactness tests.

tests/test_tiers.py checks that every name here is a test that exists, that every registered
law has its exactness test, and that no exactness test is slow.
"""
from __future__ import annotations

#: whole modules in the slow tier, and why
SLOW_MODULES = {
    "test_firmware.py": "the Cortex-M4F cross builds, QEMU and the sanitizer fuzz",
    "test_fastsim.py": "the compiled closed loop (a C++ build of minutes on a cold cache)",
    "test_fastsim_readings.py": "the compiled closed loop's readings, contact and surface plants (its C++ build)",
    "test_campaign.py": "campaigns run the compiled loop",
    "test_reference.py": "the Pinocchio C++ reference of mac bench",
}

#: test functions in the slow tier because they build a C++ program of the harness, and which
NEEDS_CPP = {
    "test_report.py::test_images_are_embedded_pngs_and_nothing_is_external": "the report's campaign (compiled loop)",
    "test_report.py::test_verify_table_equals_mac_verify": "the report's campaign (compiled loop)",
    "test_report.py::test_campaign_section_has_histograms_and_percentiles": "the report's campaign (compiled loop)",
}

def _exactness() -> dict[str, str]:
    """``@pytest.mark.exactness("<law>", ...)`` in the test modules, read from their source
    (no import): each law's name in mac.laws.REGISTRY to its test, ``module::function``."""
    import ast
    from pathlib import Path

    out: dict[str, str] = {}
    for path in sorted(Path(__file__).parent.glob("test_*.py")):
        for fn in ast.parse(path.read_text()).body:
            for d in getattr(fn, "decorator_list", ()):
                if isinstance(d, ast.Call) and ast.unparse(d.func) == "pytest.mark.exactness":
                    for arg in d.args:
                        out[ast.literal_eval(arg)] = f"{path.name}::{fn.name}"
    return out


#: one test per law (its name in mac.laws.REGISTRY, marked ``@pytest.mark.exactness(name)``
#: beside the law's other tests; tests/test_tiers.py checks that every registered law has one)
#: that proves the law exact on its model: the closed-loop error follows the designed linear
#: response, or the compiled step is the paper's law
EXACTNESS = _exactness()

#: test functions (all their parameters) in the slow tier: measured seconds (the slowest case)
SLOW = {
    "test_adaptive_sliding_mode.py::test_the_estimates_start_at_the_models_parameters_and_reset_restores_them": 5.5,
    "test_c_integration.py::test_bench_times_a_law_without_step": 11.5,
    "test_c_integration.py::test_cmake_builds_the_static_libraries": 3.7,
    "test_c_integration.py::test_cpp_caller_links_against_the_c_objects": 3.8,
    "test_c_integration.py::test_double_and_float_controllers_in_one_program": 17.5,
    "test_c_integration.py::test_nan_guards_survive_fast_math": 3.7,
    "test_c_integration.py::test_state_space_laws_are_warning_free_prefixed_and_static_free": 11.9,
    "test_c_integration.py::test_symbols_are_prefixed_and_there_is_no_mutable_static_data": 3.9,
    "test_closed_chain.py::test_free_internal_wrench_gives_the_minimum_weighted_energy_distribution": 9.9,
    "test_closed_chain.py::test_internal_wrench_in_the_plant_tracks_the_command": 5.2,
    "test_closed_chain.py::test_three_arms_track_a_quintic": 6.8,
    "test_closed_loop_actuated.py::test_explicit_poles_response": 5.0,
    "test_closed_loop_actuated.py::test_rest_to_rest_tracking_with_lq": 4.1,
    "test_codegen_size.py::test_a_bad_optimize_value_exits_2_with_one_line": 4.5,
    "test_codegen_size.py::test_size_build_gives_the_speed_builds_torques": 7.4,
    "test_conditioning.py::test_no_trusted_torque_below_a_tenth_of_the_threshold": 8.0,
    "test_mjcf.py::test_the_closed_loop_on_mujoco_loading_the_file_is_the_pinocchio_loop": 23.2,
    "test_controller.py::test_c_model_functions_equal_casadi": 3.3,
    "test_controller.py::test_cli_compile_and_simulate": 9.2,
    "test_controller.py::test_independent_arms_are_decoupled_block_by_block": 4.1,
    "test_curved_contact.py::test_errors_on_the_ellipsoid_follow_the_designed_response": 9.5,
    "test_curved_contact.py::test_the_panda_on_the_sphere_on_mujoco_and_pinocchio": 13.5,
    "test_describe.py::test_cli_exit_codes": 3.6,
    "test_face_contact.py::test_the_face_on_mujoco_closed_loop": 5.7,
    "test_hybrid.py::test_a_ur5_slides_10_cm_pressing_15_n_with_a_wrong_stiffness": 14.6,
    "test_hybrid.py::test_force_integral_follows_its_designed_response": 13.3,
    "test_hybrid.py::test_force_integral_fuzzed_under_sanitizers": 5.0,
    "test_hybrid.py::test_force_integral_removes_the_offsets_of_a_wrong_model": 24.4,
    "test_hybrid.py::test_make_and_break_contact": 7.3,
    "test_hybrid.py::test_the_hybrid_ur5_on_mujoco": 24.0,
    "test_hybrid.py::test_the_measured_wrench_cancels_in_the_dynamics": 4.7,
    "test_hybrid.py::test_two_arms_squeeze_and_carry_a_free_box": 26.9,
    "test_hybrid.py::test_worker_and_coworker_carry_the_box": 13.6,
    "test_hybrid.py::test_worker_and_coworker_follow_the_designed_response": 31.3,
    "test_joint_torque_force.py::test_the_cli_refuses_a_bad_force_from_in_one_line": 6.0,
    "test_joint_torque_force.py::test_the_estimate_is_the_plants_contact_wrench": 7.8,
    "test_joint_torque_force.py::test_the_step_with_joint_torques_is_the_step_with_the_sensor": 4.3,
    "test_leader_follower.py::test_coordinator_with_force_feedback_follows_its_designed_response": 17.1,
    "test_lq_integral.py::test_closed_chain_with_heavier_links": 4.3,
    "test_lq_integral.py::test_hybrid_force_and_pose_with_heavier_links": 6.9,
    "test_lq_integral.py::test_integral_removes_the_error_of_heavier_links": 6.2,
    "test_lq_integral.py::test_the_c_is_warning_free": 3.1,
    "test_lq_integral.py::test_the_integrals_fuzzed_under_sanitizers": 3.2,
    "test_leader_follower.py::test_finite_horizon_coordinator_follows_its_riccati_response": 13.4,
    "test_leader_follower.py::test_the_cli_refuses_a_bad_leader_in_one_line": 4.5,
    "test_leader_follower.py::test_the_step_is_the_law_of_eq_28_to_31": 3.2,
    "test_leader_follower.py::test_the_plan_followers_step_is_fig_3s_law": 6.0,
    "test_leader_follower.py::test_plan_followers_relative_error_follows_the_closed_form": 7.0,
    "test_leader_follower.py::test_the_plan_followers_finite_tables_follow_their_riccati_response": 8.0,
    "test_leader_follower.py::test_plan_follower_with_force_feedback_follows_its_designed_response": 15.0,
    "test_leader_follower.py::test_two_followers_of_one_leader_follow_their_closed_forms": 20.0,
    "test_leader_follower.py::test_two_followers_with_force_feedback_follow_their_designed_response": 20.6,
    "test_planning.py::test_the_cli_refuses_a_run_shorter_than_its_planned_move_in_one_line": 5.0,
    "test_output_folder.py::test_compile_waits_for_the_lock_holder_and_leaves_no_lock_file": 4.3,
    "test_output_folder.py::test_concurrent_compiles_into_one_folder_both_finish_with_one_complete_output": 6.2,
    "test_output_folder.py::test_killed_compile_leaves_temporaries_that_the_next_compile_removes": 3.4,
    "test_output_folder.py::test_read_only_file_system_is_refused": 3.9,
    "test_output_folder.py::test_stale_library_under_the_expected_name_is_rebuilt": 4.6,
    "test_paper.py::test_torque_scale_runs_the_same_in_both_loops": 3.2,
    "test_plots.py::test_adaptive_sliding_mode_draws_the_estimates_beside_the_plant": 4.9,
    "test_plots.py::test_flexible_draws_spring_deflections_in_their_units": 5.2,
    "test_plots.py::test_leader_follower_draws_the_relative_error_and_its_rate": 3.1,
    "test_plots.py::test_variable_structure_draws_fn_fnd_and_the_sliding_variables": 3.9,
    "test_plots.py::test_voltage_draws_currents_and_voltages": 4.2,
    "test_redundant_chain.py::test_baxter_two_arms_exact_and_along_the_quintic": 4.5,
    "test_redundant_chain.py::test_two_pandas_track_a_quintic_with_the_commanded_internal_wrench": 4.6,
    "test_report.py::test_every_section_present": 10.8,
    "test_simulate_cli.py::test_closed_chain_without_a_default_is_refused": 3.9,
    "test_sampled_voltage.py::test_the_held_voltage_is_the_exact_discretization_of_the_current": 11.4,  # (two compiles)
    "test_sampled_voltage.py::test_one_held_tick_on_the_plant_ends_at_the_continuous_laws_current": 11.4,  # (alone: the same)
    "test_sampled_flexible.py::test_the_held_torque_is_the_exact_discretization_of_the_motor": 32.0,  # (two UR5 compiles)
    "test_stiffness_error.py::test_both_loops_run_the_plants_springs": 17.2,  # (and the compiled loop's build)
    "test_simulate_cli.py::test_damped_ticks_fail_the_run_unless_allowed": 3.1,
    "test_simulate_cli.py::test_table_has_paper_columns_only_for_the_paper_system": 4.7,
    "test_simulate_cli.py::test_the_table_runs_status_line_names_the_law": 22.2,  # (two compiles of 004's chain)
}


def is_slow(nodeid: str) -> bool:
    """Whether the test `nodeid` (``tests/test_x.py::test_y[case]``) is in the slow tier by
    this module (a ``@pytest.mark.slow`` in place marks more)."""
    path, _, name = nodeid.partition("::")
    module = path.rsplit("/", 1)[-1]
    test = f"{module}::{name.split('[')[0]}"
    return module in SLOW_MODULES or test in SLOW or test in NEEDS_CPP
