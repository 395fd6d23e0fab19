#include "io/svg_chart.hpp"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <stdexcept>

extern char** environ;

namespace crumble {

std::vector<double> nice_ticks(double lo, double hi, int target) {
    if (!(hi > lo))
        hi = lo + 1.0;
    const double raw = (hi - lo) / target;
    const double power = std::pow(10.0, std::floor(std::log10(raw)));
    double step = power;
    for (double m : {1.0, 2.0, 5.0, 10.0})
        if (m * power >= raw) {
            step = m * power;
            break;
        }
    std::vector<double> ticks;
    for (double t = std::ceil(lo / step) * step; t <= hi + 1e-9 * step; t += step)
        ticks.push_back(std::abs(t) < 1e-12 * step ? 0.0 : t);
    return ticks;
}

namespace {

const char* const colours[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e",
                               "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"};

std::string label_of(double v) {
    std::ostringstream s;
    s.precision(4);
    s << v;
    return s.str();
}

std::string escape(const std::string& text) {
    std::string out;
    for (char c : text) {
        if (c == '<')
            out += "&lt;";
        else if (c == '>')
            out += "&gt;";
        else if (c == '&')
            out += "&amp;";
        else
            out += c;
    }
    return out;
}

} // namespace

std::string chart_svg(const Chart& c) {
    const bool fixed_x = c.x_lo < c.x_hi;
    const auto shown = [&](double x, double y) {
        return std::isfinite(x) && std::isfinite(y) && (!fixed_x || (x >= c.x_lo && x <= c.x_hi));
    };
    const auto spread = [](const ChartSeries& s, std::size_t k) {
        return k < s.lo.size() && k < s.hi.size() && std::isfinite(s.lo[k]) &&
               std::isfinite(s.hi[k]);
    };
    double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
    for (const ChartSeries& s : c.series)
        for (std::size_t k = 0; k < s.x.size(); ++k) {
            if (!shown(s.x[k], s.y[k]))
                continue;
            x0 = std::min(x0, s.x[k]), x1 = std::max(x1, s.x[k]);
            y0 = std::min(y0, s.y[k]), y1 = std::max(y1, s.y[k]);
            if (spread(s, k))
                y0 = std::min(y0, s.lo[k]), y1 = std::max(y1, s.hi[k]);
        }
    if (!std::isfinite(x0))
        x0 = 0, x1 = 1, y0 = 0, y1 = 1;
    if (fixed_x)
        x0 = c.x_lo, x1 = c.x_hi;
    const std::vector<double> xt = nice_ticks(x0, x1), yt = nice_ticks(y0, y1);
    x0 = std::min(x0, xt.front()), x1 = std::max(x1, xt.back());
    y0 = std::min(y0, yt.front()), y1 = std::max(y1, yt.back());
    if (x1 == x0)
        x1 = x0 + 1;
    if (y1 == y0)
        y1 = y0 + 1;

    const double left = 90, right = 20, top = 40, bottom = 60;
    const double legend_row = 18;
    const double legend = legend_row * static_cast<double>(c.series.size()) + 6;
    const double height = c.height + legend;
    const double w = c.width - left - right, h = c.height - top - bottom;
    const auto px = [&](double x) { return left + (x - x0) / (x1 - x0) * w; };
    const auto py = [&](double y) { return top + h - (y - y0) / (y1 - y0) * h; };

    std::ostringstream o;
    o.precision(6);
    o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << c.width << "\" height=\"" << height
      << "\" viewBox=\"0 0 " << c.width << ' ' << height
      << "\" font-family=\"sans-serif\" font-size=\"13\">\n"
      << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
      << "<text x=\"" << c.width / 2 << "\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">"
      << escape(c.title) << "</text>\n";
    for (double t : xt)
        o << "<line x1=\"" << px(t) << "\" y1=\"" << top << "\" x2=\"" << px(t) << "\" y2=\""
          << top + h << "\" stroke=\"#e4e4e4\"/>\n<text x=\"" << px(t) << "\" y=\"" << top + h + 18
          << "\" text-anchor=\"middle\">" << label_of(t) << "</text>\n";
    for (double t : yt)
        o << "<line x1=\"" << left << "\" y1=\"" << py(t) << "\" x2=\"" << left + w << "\" y2=\""
          << py(t) << "\" stroke=\"#e4e4e4\"/>\n<text x=\"" << left - 6 << "\" y=\"" << py(t) + 4
          << "\" text-anchor=\"end\">" << label_of(t) << "</text>\n";
    o << "<rect x=\"" << left << "\" y=\"" << top << "\" width=\"" << w << "\" height=\"" << h
      << "\" fill=\"none\" stroke=\"black\"/>\n"
      << "<text x=\"" << left + w / 2 << "\" y=\"" << c.height - 16 << "\" text-anchor=\"middle\">"
      << escape(c.x_label) << "</text>\n"
      << "<text transform=\"translate(22," << top + h / 2
      << ") rotate(-90)\" text-anchor=\"middle\">" << escape(c.y_label) << "</text>\n";
    for (std::size_t k = 0; k < c.series.size(); ++k) {
        const ChartSeries& s = c.series[k];
        const char* colour = colours[k % std::size(colours)];
        if (!s.markers && !s.lo.empty()) {
            // The band: along the top edge, back along the bottom, over each
            // stretch of points that have a spread.
            for (std::size_t i = 0; i < s.x.size();) {
                std::size_t j = i;
                while (j < s.x.size() && shown(s.x[j], s.y[j]) && spread(s, j))
                    ++j;
                if (j - i >= 2) {
                    o << "<polygon fill=\"" << colour << "\" fill-opacity=\"0.18\" stroke=\"none\" "
                      << "points=\"";
                    for (std::size_t m = i; m < j; ++m)
                        o << px(s.x[m]) << ',' << py(s.hi[m]) << ' ';
                    for (std::size_t m = j; m-- > i;)
                        o << px(s.x[m]) << ',' << py(s.lo[m]) << ' ';
                    o << "\"/>\n";
                }
                i = j > i ? j : i + 1;
            }
        }
        if (s.markers)
            for (std::size_t i = 0; i < s.x.size(); ++i)
                if (shown(s.x[i], s.y[i]) && spread(s, i))
                    o << "<line x1=\"" << px(s.x[i]) << "\" y1=\"" << py(s.lo[i]) << "\" x2=\""
                      << px(s.x[i]) << "\" y2=\"" << py(s.hi[i]) << "\" stroke=\"" << colour
                      << "\" stroke-width=\"1.4\"/>\n";
        o << "<polyline fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"1.6\" points=\"";
        for (std::size_t i = 0; i < s.x.size(); ++i)
            if (shown(s.x[i], s.y[i]))
                o << px(s.x[i]) << ',' << py(s.y[i]) << ' ';
        o << "\"/>\n";
        if (s.markers)
            for (std::size_t i = 0; i < s.x.size(); ++i)
                if (shown(s.x[i], s.y[i]))
                    o << "<circle cx=\"" << px(s.x[i]) << "\" cy=\"" << py(s.y[i])
                      << "\" r=\"3.5\" fill=\"" << colour << "\"/>\n";
        const double ly = c.height + 4 + legend_row * static_cast<double>(k);
        o << "<line x1=\"" << left + 12 << "\" y1=\"" << ly << "\" x2=\"" << left + 36 << "\" y2=\""
          << ly << "\" stroke=\"" << colour << "\" stroke-width=\"2\"/>\n<text x=\"" << left + 42
          << "\" y=\"" << ly + 4 << "\">" << escape(s.label) << "</text>\n";
    }
    o << "</svg>\n";
    return o.str();
}

namespace {

// The program's path on PATH, or "".
std::string on_path(const std::string& program) {
    const char* path = std::getenv("PATH");
    std::stringstream dirs(path ? path : "/usr/bin:/bin");
    for (std::string dir; std::getline(dirs, dir, ':');) {
        const std::string candidate = (dir.empty() ? "." : dir) + "/" + program;
        if (::access(candidate.c_str(), X_OK) == 0)
            return candidate;
    }
    return "";
}

} // namespace

bool svg_to_png_available() {
    return !on_path("rsvg-convert").empty();
}

void svg_to_png(const std::filesystem::path& svg, const std::filesystem::path& png) {
    const std::string program = on_path("rsvg-convert");
    if (program.empty())
        throw std::runtime_error("PNG output needs rsvg-convert (Debian package librsvg2-bin)");
    const std::string partial = png.string() + ".partial";
    const std::string svg_text = svg.string();
    std::vector<const char*> argv = {"rsvg-convert",   "-f",   "png", "-o", partial.c_str(),
                                     svg_text.c_str(), nullptr};
    pid_t pid = 0;
    const int spawned = ::posix_spawn(&pid, program.c_str(), nullptr, nullptr,
                                      const_cast<char* const*>(argv.data()), environ);
    if (spawned != 0)
        throw std::runtime_error("cannot run " + program + ": " + std::strerror(spawned));
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0)
        if (errno != EINTR)
            throw std::runtime_error(std::string("waitpid: ") + std::strerror(errno));
    std::error_code ec;
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        std::filesystem::remove(partial, ec);
        throw std::runtime_error("rsvg-convert failed on " + svg_text);
    }
    std::filesystem::rename(partial, png);
}

} // namespace crumble
