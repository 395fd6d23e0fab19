// crumble: the command-line front end. Each subcommand lives in its own file.

#include "apps/build_info.hpp"
#include "apps/run_command.hpp"
#include "engine/errors.hpp"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>

int main(int argc, char** argv) {
    CLI::App app{"crumble: discrete element simulation of crushable granular materials"};
    app.require_subcommand(0, 1);
    app.set_version_flag("--version", crumble::version_line());

    crumble::RunOptions run;
    CLI::App* run_cmd = app.add_subcommand("run", "run a scene");
    run_cmd->add_option("scene", run.scene, "scene file (TOML)")->required();
    run_cmd->add_option("-o,--output", run.output, "output directory (default out/<scene name>)");
    run_cmd->add_option("--set", run.overrides, "override a scene key: --set run.dt=1e-7")
        ->type_name("KEY=VALUE");
    run_cmd->add_option("--threads", run.threads, "worker threads (default: all cores)")
        ->check(CLI::PositiveNumber);
    run_cmd->add_flag("--force", run.force, "replace a previous run in the output directory");

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    }
    try {
        if (*run_cmd)
            return crumble::run_command(run);
        std::cout << app.help();
        return 0;
    } catch (const crumble::InputError& e) {
        std::fprintf(stderr, "crumble: %s\n", e.what());
        return 2;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "crumble: error: %s\n", e.what());
        return 1;
    }
}
