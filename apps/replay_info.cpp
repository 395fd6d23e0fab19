#include "apps/replay.hpp"
#include "engine/core/errors.hpp"
#include "io/trajectory_codec.hpp"

#include <charconv>
#include <iostream>

namespace crumble {

std::size_t frame_number(const TrajectoryReader& reader, const std::string& text) {
    if (reader.frames() == 0)
        throw InputError("the trajectory holds no frames");
    if (text == "last")
        return reader.frames() - 1;
    std::size_t k = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), k);
    if (ec != std::errc() || end != text.data() + text.size())
        throw InputError("--frame: expected a frame number or \"last\", got '" + text + "'");
    if (k >= reader.frames())
        throw InputError("--frame: frame " + text + " does not exist (frames 0 to " +
                         std::to_string(reader.frames() - 1) + ")");
    return k;
}

int replay_info(const std::filesystem::path& file) {
    TrajectoryReader reader(file);
    const TrajectoryHeader& h = reader.header();
    std::uint64_t particle_frames = 0;
    for (std::size_t k = 0; k < reader.frames(); ++k)
        particle_frames += reader.frame_info(k).particles;
    const bool any = reader.frames() > 0;
    const FrameInfo first = any ? reader.frame_info(0) : FrameInfo{};
    const FrameInfo last = any ? reader.frame_info(reader.frames() - 1) : FrameInfo{};
    nlohmann::json header = codec::header_json(h);
    header.erase("scene");
    nlohmann::json info = {
        {"file", file.string()},
        {"version", h.version},
        {"complete", !reader.recovered()},
        {"ignored_tail_bytes", reader.tail_bytes()},
        {"frames", reader.frames()},
        {"time_first", first.time},
        {"time_last", last.time},
        {"step_first", first.step},
        {"step_last", last.step},
        {"particles_first", first.particles},
        {"particles_last", last.particles},
        {"contacts_last", last.contacts},
        {"breakages", reader.event_count()},
        {"bytes", reader.file_bytes()},
        {"bytes_per_particle_frame", particle_frames ? static_cast<double>(reader.file_bytes()) /
                                                           static_cast<double>(particle_frames)
                                                     : 0.0},
        {"header", header},
        {"scene", h.scene_text}};
    std::cout << info.dump(2) << '\n';
    return 0;
}

} // namespace crumble
