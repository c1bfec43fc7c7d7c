// SPDX-License-Identifier: Apache-2.0
/// @file Sweep.cpp
/// @brief `spindrift sweep`: the driver. It checks every rung before the first runs, runs each
/// in a forked child process, fits the convergence orders and writes sweep.csv, sweep.json and
/// the gnuplot plot of error against wall time. The cases themselves are in SweepCases.cpp.
#include <spindrift/Sweep.h>

#include "commands/SweepCases.h"

#include <tbb/global_control.h>

#include <poll.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>

namespace spindrift {

using Json = nlohmann::json;
using OrderedJson = nlohmann::ordered_json; // sweep.json keeps its keys in reading order
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double secondsSince(Clock::time_point start)
{
    return std::chrono::duration<double>(Clock::now() - start).count();
}

double lookup(const std::vector<std::pair<std::string, double>>& list, const std::string& name)
{
    for (const auto& [n, v] : list)
        if (n == name) return v;
    return kNaN;
}

std::string trim(const std::string& s)
{
    const size_t a = s.find_first_not_of(" \t"), b = s.find_last_not_of(" \t");
    return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

/// The last component of a JSON path, for short labels: "particle_level_set.particles_per_cell"
/// -> "particles_per_cell".
std::string shortKey(const std::string& key)
{
    const size_t dot = key.rfind('.');
    return dot == std::string::npos ? key : key.substr(dot + 1);
}

std::string settingOf(const std::string& key, const std::string& value)
{
    return key.empty() ? "" : key + "=" + value;
}

/// NaN and infinities have no JSON number: null.
Json jsonNumber(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }
double fromJson(const Json& v) { return v.is_number() ? v.get<double>() : kNaN; }

// --- the child -------------------------------------------------------------------------------

/// Run @a rung in this (child) process and answer one JSON line. The child is a fresh TBB
/// process: the parent never started TBB, so the thread limit set here holds.
std::string childRun(const sweepcases::Rung& rung, int threads)
{
    Json out;
    try {
        std::optional<tbb::global_control> limit;
        if (threads > 0)
            limit.emplace(tbb::global_control::max_allowed_parallelism, size_t(threads));
        const auto start = Clock::now();
        const sweepcases::Measures m = sweepcases::runRung(rung);
        const double wall = secondsSince(start);
        struct rusage usage {};
        getrusage(RUSAGE_SELF, &usage);
        out["ok"] = true;
        out["errors"] = Json::array();
        for (const auto& [n, v] : m.errors)
            out["errors"].push_back(Json::array({n, jsonNumber(v)}));
        out["values"] = Json::array();
        for (const auto& [n, v] : m.values)
            out["values"].push_back(Json::array({n, jsonNumber(v)}));
        out["wall_seconds"] = wall;
        out["peak_memory_mb"] = double(usage.ru_maxrss) / 1024.0; // kB on Linux
        out["substeps"] = m.substeps;
        out["cg_iterations"] = m.cgIterations;
    } catch (const std::exception& e) {
        out = Json{{"ok", false}, {"failure", e.what()}};
    } catch (...) {
        out = Json{{"ok", false}, {"failure", "unknown exception"}};
    }
    return out.dump(-1, ' ', false, Json::error_handler_t::replace) + "\n";
}

/// Fork, run @a rung in the child, read its answer through a pipe. @a tick(seconds) is called
/// about once a second while the child runs.
SweepRow runInChild(const sweepcases::Rung& rung, int threads,
                    const std::function<void(double)>& tick)
{
    SweepRow row;
    row.value = rung.value;
    row.resolution = rung.resolution;
    int fds[2];
    if (pipe(fds) != 0) {
        row.failure = std::string("pipe: ") + std::strerror(errno);
        return row;
    }
    std::fflush(nullptr); // the child must not inherit (and flush again) buffered output
    const pid_t pid = fork();
    if (pid < 0) {
        row.failure = std::string("fork: ") + std::strerror(errno);
        close(fds[0]);
        close(fds[1]);
        return row;
    }
    if (pid == 0) {
        close(fds[0]);
        dup2(STDERR_FILENO, STDOUT_FILENO); // what the case prints must not mix into the table
        const std::string line = childRun(rung, threads);
        for (size_t done = 0; done < line.size();) {
            const ssize_t k = write(fds[1], line.data() + done, line.size() - done);
            if (k < 0 && errno == EINTR) continue;
            if (k <= 0) break;
            done += size_t(k);
        }
        _exit(0); // no atexit handlers or static destructors of the parent's copy
    }
    close(fds[1]);
    const auto start = Clock::now();
    std::string text;
    char buffer[4096];
    for (;;) {
        pollfd p{fds[0], POLLIN, 0};
        const int ready = poll(&p, 1, 1000);
        if (ready == 0) {
            if (tick) tick(secondsSince(start));
            continue;
        }
        if (ready < 0) {
            if (errno == EINTR) continue;
            break;
        }
        const ssize_t k = read(fds[0], buffer, sizeof buffer);
        if (k > 0) text.append(buffer, size_t(k));
        else if (k == 0 || errno != EINTR) break;
    }
    close(fds[0]);
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {}

    if (WIFSIGNALED(status)) {
        row.failure = "killed by signal " + std::to_string(WTERMSIG(status)) + " (" +
                      strsignal(WTERMSIG(status)) + ")";
        return row;
    }
    // The answer is the child's last line.
    std::string answer;
    if (const size_t end = text.find_last_not_of('\n'); end != std::string::npos) {
        const size_t nl = text.rfind('\n', end);
        const size_t begin = nl == std::string::npos ? 0 : nl + 1;
        answer = text.substr(begin, end + 1 - begin);
    }
    const Json j = Json::parse(answer, nullptr, false);
    if (j.is_discarded() || !j.is_object()) {
        row.failure = "exited with status " +
                      std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) +
                      " without a result";
        return row;
    }
    if (!j.value("ok", false)) {
        row.failure = j.value("failure", std::string("failed"));
        return row;
    }
    for (const Json& e : j.at("errors"))
        row.errors.emplace_back(e.at(0).get<std::string>(), fromJson(e.at(1)));
    for (const Json& e : j.at("values"))
        row.values.emplace_back(e.at(0).get<std::string>(), fromJson(e.at(1)));
    row.wallSeconds = fromJson(j.at("wall_seconds"));
    row.peakMemoryMB = fromJson(j.at("peak_memory_mb"));
    row.substeps = j.at("substeps").get<int>();
    row.cgIterations = j.at("cg_iterations").get<int64_t>();
    row.ok = true;
    return row;
}

// --- fits and files --------------------------------------------------------------------------

/// p in error ~ dx^p ~ N^-p: minus the least-squares slope of log(error) against log(N), over
/// the rungs of @a value with a positive, finite error.
double fitOrder(const std::vector<SweepRow>& rows, const std::string& value,
                const std::string& error)
{
    std::vector<std::pair<double, double>> xy;
    for (const SweepRow& r : rows) {
        if (!r.ok || r.value != value) continue;
        const double e = r.error(error);
        if (std::isfinite(e) && e > 0) xy.emplace_back(std::log(double(r.resolution)), std::log(e));
    }
    if (xy.size() < 2) return kNaN;
    double mx = 0, my = 0;
    for (const auto& [x, y] : xy) {
        mx += x;
        my += y;
    }
    mx /= double(xy.size());
    my /= double(xy.size());
    double sxx = 0, sxy = 0;
    for (const auto& [x, y] : xy) {
        sxx += (x - mx) * (x - mx);
        sxy += (x - mx) * (y - my);
    }
    return sxx > 0 ? -sxy / sxx : kNaN;
}

std::string formatNumber(double v, const char* format = "%.9g")
{
    if (!std::isfinite(v)) return "";
    char text[64];
    std::snprintf(text, sizeof(text), format, v);
    return text;
}

std::string csvField(const std::string& s)
{
    if (s.find_first_of(",\"\n") == std::string::npos) return s;
    std::string q = "\"";
    for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
}

/// Names of the rows' values in order of first appearance (failed rows have none).
std::vector<std::string> valueNames(const std::vector<SweepRow>& rows)
{
    std::vector<std::string> names;
    for (const SweepRow& r : rows)
        for (const auto& [n, v] : r.values)
            if (std::find(names.begin(), names.end(), n) == names.end()) names.push_back(n);
    return names;
}

void writeCsv(const SweepResult& r, const std::string& path)
{
    std::ofstream out(path);
    const std::vector<std::string> values = valueNames(r.rows);
    out << "case,param,value,resolution,ok";
    for (const std::string& e : r.errorNames) out << ',' << e;
    out << ",wall_seconds,peak_memory_mb,substeps,cg_iterations";
    for (const std::string& v : values) out << ',' << v;
    out << ",failure\n";
    for (const SweepRow& row : r.rows) {
        out << r.caseName << ',' << csvField(r.paramKey) << ',' << csvField(row.value) << ','
            << row.resolution << ',' << (row.ok ? 1 : 0);
        for (const std::string& e : r.errorNames) out << ',' << formatNumber(row.error(e));
        out << ',' << (row.ok ? formatNumber(row.wallSeconds, "%.3f") : "") << ','
            << (row.ok ? formatNumber(row.peakMemoryMB, "%.1f") : "") << ','
            << (row.ok ? std::to_string(row.substeps) : "") << ','
            << (row.ok ? std::to_string(row.cgIterations) : "");
        for (const std::string& v : values) out << ',' << formatNumber(lookup(row.values, v));
        out << ',' << csvField(row.failure) << '\n';
    }
    if (!out) throw InputError(path + ": cannot write");
}

/// A gnuplot string literal.
std::string gpString(const std::string& s)
{
    std::string q = "\"";
    for (char c : s) {
        if (c == '"' || c == '\\') q += '\\';
        q += c;
    }
    return q + "\"";
}

std::string seriesLabel(const SweepResult& r, const std::string& value)
{
    return r.paramKey.empty() ? std::string("default settings")
                              : shortKey(r.paramKey) + "=" + value;
}

/// Write DIR/sweep.dat and DIR/sweep.gp and run gnuplot on them; sets plotPath or warning.
void writePlot(SweepResult& r)
{
    const fs::path dir(r.outDir);
    std::ofstream dat(dir / "sweep.dat");
    dat << "# spindrift sweep " << r.caseName
        << ": one block per error measure and setting; columns N, wall_seconds, error\n";
    struct Series {
        size_t index, colour;
        std::string title;
    };
    std::vector<std::vector<Series>> panels(r.errorNames.size());
    size_t index = 0;
    for (size_t e = 0; e < r.errorNames.size(); ++e)
        for (size_t v = 0; v < r.paramValues.size(); ++v) {
            std::string rows;
            for (const SweepRow& row : r.rows) {
                const double err = row.error(r.errorNames[e]);
                if (row.ok && row.value == r.paramValues[v] && std::isfinite(err) && err > 0 &&
                    row.wallSeconds > 0)
                    rows += std::to_string(row.resolution) + " " +
                            formatNumber(row.wallSeconds) + " " + formatNumber(err) + "\n";
            }
            if (rows.empty()) continue; // log axes cannot show a zero error
            dat << "# " << r.errorNames[e] << ", " << seriesLabel(r, r.paramValues[v]) << "\n"
                << rows << "\n\n";
            const double p = r.fits[v].order(r.errorNames[e]);
            panels[e].push_back({index++, v + 1,
                                 seriesLabel(r, r.paramValues[v]) + ", p = " +
                                     (std::isfinite(p) ? formatNumber(p, "%.2f") : "n/a")});
        }
    dat.close();

    size_t shown = 0;
    for (const auto& p : panels) shown += !p.empty();
    if (shown == 0) {
        r.warning = "sweep: nothing to plot (no rung has a positive error); wrote sweep.csv and "
                    "sweep.json";
        return;
    }
    const size_t cols = shown > 2 ? 2 : 1, rowsOfPanels = (shown + cols - 1) / cols;
    std::string ladder;
    for (int n : r.resolutions) ladder += (ladder.empty() ? "" : ", ") + std::to_string(n);

    std::ofstream gp(dir / "sweep.gp");
    gp << "# spindrift sweep " << r.caseName << ": error against wall time, one line per setting,\n"
       << "# its points the resolutions N = " << ladder << " (" << r.resolutionMeaning << ").\n"
       << "# p: fitted order, error ~ dx^p. Redraw with `gnuplot sweep.gp` in this folder.\n"
       << "if (strstrt(GPVAL_TERMINALS, \"pngcairo\") > 0) {\n"
       << "    set terminal pngcairo size " << 640 * cols << "," << 440 * rowsOfPanels
       << " font \",10\"\n"
       << "} else {\n"
       << "    set terminal png size " << 640 * cols << "," << 440 * rowsOfPanels << "\n"
       << "}\n"
       << "set termoption noenhanced\n"
       << "set output \"sweep.png\"\n"
       << "set logscale xy\n"
       << "set format xy \"%g\"\n"
       << "set grid\n"
       << "set key top right\n"
       << "set xlabel \"wall time (s)\"\n"
       << "set multiplot layout " << rowsOfPanels << "," << cols << " title "
       << gpString(r.caseName + ": error against wall time (point labels: N, " +
                   r.resolutionMeaning + ")")
       << "\n";
    for (size_t e = 0; e < panels.size(); ++e) {
        if (panels[e].empty()) continue;
        const std::string label = e < r.errorLabels.size() ? r.errorLabels[e] : r.errorNames[e];
        gp << "set title " << gpString(label) << "\n"
           << "set ylabel " << gpString(r.errorNames[e]) << "\n"
           << "plot ";
        for (size_t s = 0; s < panels[e].size(); ++s) {
            const Series& series = panels[e][s];
            gp << (s ? ", \\\n     " : "") << "\"sweep.dat\" index " << series.index
               << " using 2:3 with linespoints lt " << series.colour << " lw 2 pt 7 title "
               << gpString(series.title) << ", \\\n     \"sweep.dat\" index " << series.index
               << " using 2:3:1 with labels offset char 1,0.7 tc lt " << series.colour
               << " notitle";
        }
        gp << "\n";
    }
    gp << "unset multiplot\n";
    gp.close();

    if (std::system("command -v gnuplot >/dev/null 2>&1") != 0) {
        r.warning = "sweep: gnuplot not found (Debian package gnuplot-nox), so no sweep.png; "
                    "sweep.csv, sweep.json and sweep.gp are written";
        return;
    }
    std::string quoted = "'";
    for (char c : r.outDir) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
    quoted += "'";
    std::error_code ec;
    fs::remove(dir / "sweep.png", ec); // never report a stale plot
    const int rc = std::system(
        ("cd " + quoted + " && gnuplot sweep.gp > sweep.gnuplot.log 2>&1").c_str());
    if (rc != 0 || !fs::is_regular_file(dir / "sweep.png", ec)) {
        r.warning = "sweep: gnuplot failed, no sweep.png (see " +
                    (dir / "sweep.gnuplot.log").string() + ")";
        return;
    }
    fs::remove(dir / "sweep.gnuplot.log", ec);
    r.plotPath = (dir / "sweep.png").string();
}

OrderedJson toOrdered(const Json& j) { return OrderedJson::parse(j.dump()); }

std::string sweepJson(const SweepResult& r, const std::vector<sweepcases::Rung>& rungs, int threads)
{
    OrderedJson doc;
    doc["case"] = r.caseName;
    doc["description"] = r.description;
    doc["resolution_meaning"] = r.resolutionMeaning;
    doc["resolutions"] = r.resolutions;
    if (r.paramKey.empty()) {
        doc["param"] = nullptr;
    } else {
        OrderedJson values = OrderedJson::array();
        for (const std::string& v : r.paramValues)
            values.push_back(toOrdered(sweepcases::paramValue(v)));
        doc["param"] = {{"key", r.paramKey}, {"values", values}};
    }
    OrderedJson fixed = OrderedJson::object();
    for (const auto& [key, value] : r.fixed) fixed[key] = toOrdered(sweepcases::paramValue(value));
    doc["fixed"] = fixed;
    doc["threads"] = threads;
    doc["errors"] = r.errorNames;
    doc["error_labels"] = r.errorLabels;
    OrderedJson runs = OrderedJson::array();
    for (size_t i = 0; i < r.rows.size(); ++i) {
        const SweepRow& row = r.rows[i];
        OrderedJson run;
        run["value"] = r.paramKey.empty() ? OrderedJson(nullptr)
                                          : toOrdered(sweepcases::paramValue(row.value));
        run["resolution"] = row.resolution;
        run["ok"] = row.ok;
        run["failure"] = row.failure;
        OrderedJson errors = OrderedJson::object(), values = OrderedJson::object();
        for (const auto& [n, v] : row.errors) errors[n] = toOrdered(jsonNumber(v));
        for (const auto& [n, v] : row.values) values[n] = toOrdered(jsonNumber(v));
        run["errors"] = errors;
        run["values"] = values;
        run["wall_seconds"] = toOrdered(jsonNumber(row.ok ? row.wallSeconds : kNaN));
        run["peak_memory_mb"] = toOrdered(jsonNumber(row.ok ? row.peakMemoryMB : kNaN));
        run["substeps"] = row.substeps;
        run["cg_iterations"] = row.cgIterations;
        run["scene"] = toOrdered(sweepcases::rungScene(rungs[i]));
        runs.push_back(run);
    }
    doc["runs"] = runs;
    OrderedJson orders = OrderedJson::array();
    for (const SweepFit& f : r.fits) {
        OrderedJson o;
        o["value"] = r.paramKey.empty() ? OrderedJson(nullptr)
                                        : toOrdered(sweepcases::paramValue(f.value));
        OrderedJson p = OrderedJson::object();
        for (const auto& [n, v] : f.orders) p[n] = toOrdered(jsonNumber(v));
        o["order"] = p;
        orders.push_back(o);
    }
    doc["orders"] = orders;
    doc["files"] = {{"csv", r.csvPath},
                    {"json", r.jsonPath},
                    {"plot", r.plotPath.empty() ? OrderedJson(nullptr) : OrderedJson(r.plotPath)}};
    return doc.dump(2, ' ', false, OrderedJson::error_handler_t::replace);
}

} // namespace

double SweepRow::error(const std::string& name) const { return lookup(errors, name); }
double SweepFit::order(const std::string& name) const { return lookup(orders, name); }

int SweepResult::failures() const
{
    return int(std::count_if(rows.begin(), rows.end(), [](const SweepRow& r) { return !r.ok; }));
}

std::vector<int> parseResolutionList(const std::string& text)
{
    std::vector<int> list;
    size_t start = 0;
    for (;;) {
        const size_t comma = text.find(',', start);
        const std::string item =
            trim(text.substr(start, comma == std::string::npos ? comma : comma - start));
        size_t used = 0;
        int n = 0;
        try {
            n = std::stoi(item, &used);
        } catch (const std::exception&) {
            used = 0;
        }
        if (item.empty() || used != item.size() || n <= 0)
            throw InputError("--resolutions: expected positive integers separated by commas "
                             "(e.g. 32,64,128), got \"" + text + "\"");
        list.push_back(n);
        if (comma == std::string::npos) break;
        start = comma + 1;
    }
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
    return list;
}

namespace {

/// "key=v1,v2,..." for the option @a flag (--param, --set), naming it in every error.
void splitKeyValues(const std::string& flag, const std::string& text, std::string& key,
                    std::vector<std::string>& values)
{
    const size_t eq = text.find('=');
    if (eq == std::string::npos || trim(text.substr(0, eq)).empty())
        throw InputError(flag + ": expected key=" +
                         (flag == "--param" ? "v1,v2,... (e.g. time.cfl=0.5,1,2)"
                                            : "value (e.g. time.fps=30)") +
                         ", got \"" + text + "\"");
    key = trim(text.substr(0, eq));
    values.clear();
    // Split at the commas outside brackets and quotes, so array and string values survive.
    std::string item;
    int depth = 0;
    bool quoted = false;
    const std::string list = text.substr(eq + 1);
    for (size_t i = 0; i <= list.size(); ++i) {
        const char c = i < list.size() ? list[i] : ',';
        if (quoted) {
            if (c == '\\' && i + 1 < list.size()) {
                item += c;
                item += list[++i];
                continue;
            }
            if (c == '"') quoted = false;
        } else if (c == '"') {
            quoted = true;
        } else if (c == '[' || c == '{') {
            ++depth;
        } else if (c == ']' || c == '}') {
            --depth;
        } else if (c == ',' && depth <= 0) {
            if (trim(item).empty())
                throw InputError(flag + " " + key + ": empty value in \"" + text + "\"");
            values.push_back(trim(item));
            item.clear();
            continue;
        }
        item += c;
    }
    if (quoted || depth != 0)
        throw InputError(flag + " " + key + ": unbalanced quotes or brackets in \"" + text + "\"");
}

} // namespace

void parseParamOption(const std::string& text, std::string& key, std::vector<std::string>& values)
{
    splitKeyValues("--param", text, key, values);
}

std::pair<std::string, std::string> parseSetOption(const std::string& text)
{
    std::string key;
    std::vector<std::string> values;
    splitKeyValues("--set", text, key, values);
    if (values.size() != 1)
        throw InputError("--set " + key + ": takes one value (a ladder of values is --param), got \"" +
                         text + "\"");
    return {key, values[0]};
}

SweepResult runSweep(const SweepOptions& o)
{
    const sweepcases::CaseInfo& info = sweepcases::findCase(o.caseName);
    if (o.threads < 0)
        throw InputError("--threads: must be >= 0, got " + std::to_string(o.threads));
    if (!o.paramKey.empty() && o.paramValues.empty())
        throw InputError("--param " + o.paramKey + ": needs at least one value");
    if (o.paramKey.empty() && !o.paramValues.empty())
        throw InputError("--param: values given without a key");

    SweepResult r;
    r.caseName = info.name;
    r.paramKey = o.paramKey;
    r.fixed = o.fixed;
    for (const auto& [key, value] : o.fixed)
        if (key == o.paramKey)
            throw InputError("--set " + key + ": is also the swept --param");
    r.paramValues = o.paramKey.empty() ? std::vector<std::string>{""} : o.paramValues;
    r.resolutions = info.defaultResolutions;
    if (!o.resolutions.empty()) {
        r.resolutions = o.resolutions;
        std::sort(r.resolutions.begin(), r.resolutions.end());
        r.resolutions.erase(std::unique(r.resolutions.begin(), r.resolutions.end()),
                            r.resolutions.end());
    }
    r.resolutionMeaning = info.resolutionMeaning;
    r.description = info.description;
    r.errorNames = info.errorNames;
    r.errorLabels = info.errorLabels;

    // Every rung is checked before the first runs: a typo in the last value must not cost the
    // others' run time. This parses scenes only: no simulation, no TBB before the forks.
    const std::string dataFile = sweepcases::findDataFile(info.name, o.dataDir);
    std::vector<sweepcases::Rung> rungs;
    for (const std::string& value : r.paramValues)
        for (int n : r.resolutions) {
            sweepcases::Rung rung{info.name, n, o.paramKey, value, dataFile, "", o.fixed};
            sweepcases::checkRung(rung);
            rungs.push_back(rung);
        }

    r.outDir = o.outDir.empty() ? "out/sweep/" + info.name : o.outDir;
    std::error_code ec;
    fs::create_directories(r.outDir, ec);
    if (ec || !fs::is_directory(r.outDir))
        throw InputError("--out " + r.outDir + ": cannot create the folder");
    r.csvPath = (fs::path(r.outDir) / "sweep.csv").string();
    r.jsonPath = (fs::path(r.outDir) / "sweep.json").string();

    const auto start = Clock::now();
    for (size_t i = 0; i < rungs.size(); ++i) {
        sweepcases::Rung& rung = rungs[i];
        SweepProgress p;
        p.rung = int(i + 1);
        p.rungs = int(rungs.size());
        p.caseName = info.name;
        p.setting = settingOf(rung.key, rung.value);
        p.resolution = rung.resolution;
        p.totalSeconds = secondsSince(start);
        if (o.progress) o.progress(p);
        // runVerify writes its VDBs: into a scratch folder that goes when the rung is done.
        fs::path scratch;
        if (!info.sceneBased) {
            std::string tmpl = (fs::temp_directory_path() / "spindrift_sweep_XXXXXX").string();
            if (mkdtemp(tmpl.data())) scratch = tmpl;
            rung.scratchDir = scratch.string();
        }
        SweepRow row = runInChild(rung, o.threads, [&](double rungSeconds) {
            if (!o.progress) return;
            p.rungSeconds = rungSeconds;
            p.totalSeconds = secondsSince(start);
            o.progress(p);
        });
        if (!scratch.empty()) fs::remove_all(scratch, ec);
        p.finished = true;
        p.ok = row.ok;
        p.totalSeconds = secondsSince(start);
        p.rungSeconds = row.ok ? row.wallSeconds : p.rungSeconds;
        if (o.progress) o.progress(p);
        r.rows.push_back(std::move(row));
    }

    for (const std::string& value : r.paramValues) {
        SweepFit fit;
        fit.value = value;
        for (const std::string& e : r.errorNames)
            fit.orders.emplace_back(e, fitOrder(r.rows, value, e));
        r.fits.push_back(fit);
    }
    writeCsv(r, r.csvPath);
    writePlot(r);
    r.json = sweepJson(r, rungs, o.threads);
    std::ofstream(r.jsonPath) << r.json << "\n";
    return r;
}

void printSweepTable(const SweepResult& r, std::FILE* out)
{
    std::string fixed;
    for (const auto& [key, value] : r.fixed) fixed += (fixed.empty() ? "; held: " : ", ") + key + "=" + value;
    std::fprintf(out, "sweep %s: %s; N = %s%s\n", r.caseName.c_str(), r.description.c_str(),
                 r.resolutionMeaning.c_str(), fixed.c_str());
    const bool param = !r.paramKey.empty();
    const std::string valueHeader = param ? shortKey(r.paramKey) : "";
    int valueWidth = int(valueHeader.size());
    for (const std::string& v : r.paramValues) valueWidth = std::max(valueWidth, int(v.size()));
    if (param) std::fprintf(out, "%-*s  ", valueWidth, valueHeader.c_str());
    std::fprintf(out, "%6s", "N");
    for (const std::string& e : r.errorNames)
        std::fprintf(out, "  %*s", std::max(11, int(e.size())), e.c_str());
    std::fprintf(out, "  %9s  %8s  %8s  %9s\n", "wall_s", "peak_MB", "substeps", "cg_iters");
    for (const SweepRow& row : r.rows) {
        if (param) std::fprintf(out, "%-*s  ", valueWidth, row.value.c_str());
        std::fprintf(out, "%6d", row.resolution);
        if (!row.ok) {
            std::fprintf(out, "  FAILED: %s\n", row.failure.c_str());
            continue;
        }
        for (const std::string& e : r.errorNames) {
            const double v = row.error(e);
            const std::string text = std::isfinite(v) ? formatNumber(v, "%.3e") : "n/a";
            std::fprintf(out, "  %*s", std::max(11, int(e.size())), text.c_str());
        }
        std::fprintf(out, "  %9.2f  %8.0f  %8d  %9lld\n", row.wallSeconds, row.peakMemoryMB,
                     row.substeps, static_cast<long long>(row.cgIterations));
    }
    for (const SweepFit& f : r.fits) {
        std::fprintf(out, "order p (error ~ dx^p), %s:", seriesLabel(r, f.value).c_str());
        for (size_t i = 0; i < f.orders.size(); ++i) {
            const double p = f.orders[i].second;
            std::fprintf(out, "%s %s %s", i ? "," : "", f.orders[i].first.c_str(),
                         std::isfinite(p) ? formatNumber(p, "%.2f").c_str() : "n/a");
        }
        std::fprintf(out, "\n");
    }
    std::fprintf(out, "files: %s, %s%s%s\n", r.csvPath.c_str(), r.jsonPath.c_str(),
                 r.plotPath.empty() ? "" : ", ", r.plotPath.c_str());
}

} // namespace spindrift
