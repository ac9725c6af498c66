// The tddm command line: one program, one subcommand per job. Each area registers its subcommands
// in its own cmd_*.cpp; main.cpp calls the registrations and turns errors into one line + exit 1.
#pragma once
#include <CLI/CLI.hpp>

namespace tddm::cli {

void add_bench_command(CLI::App& app);  // cmd_bench.cpp: tddm bench ops|model|plan|planners|data (bench/)
void add_model_commands(CLI::App& app);  // cmd_model.cpp: tddm info
void add_anchor_commands(CLI::App& app);  // cmd_anchors.cpp: tddm anchors
void add_train_commands(CLI::App& app);   // cmd_train.cpp: tddm train
void add_export_commands(CLI::App& app);  // cmd_export.cpp: tddm export
void add_infer_commands(CLI::App& app);   // cmd_infer.cpp: tddm plan, tddm evaluate
void add_data_commands(CLI::App& app);  // cmd_data.cpp: tddm scenes, tddm stats, tddm schema

void add_sim_commands(CLI::App& app);   // cmd_sim.cpp: tddm simulate, tddm split
void add_metrics_commands(CLI::App& app);  // cmd_metrics.cpp: tddm metrics (nuplan-devkit fixtures)
void add_sweep_commands(CLI::App& app);  // cmd_sweep.cpp: tddm sweep
void add_world_commands(CLI::App& app);  // cmd_world.cpp: tddm generate, render, summarize, gallery

}  // namespace tddm::cli
