// SPDX-License-Identifier: Apache-2.0
/// @file Module.cpp
/// @brief The `spindrift` Python module (pybind11): scenes from files or dicts, runs with a
/// per-frame callback that may stop them, and a frame's grids and points as numpy arrays.
///
/// A run holds no Python lock while it simulates: the callbacks take it (the frame callback from
/// the thread that writes frames, the progress check from the simulating one), so Python threads
/// go on, and Ctrl-C stops a run at the next substep with finished frames intact.
#include <spindrift/FrameData.h>
#include <spindrift/Run.h>
#include <spindrift/Scene.h>
#include <spindrift/Simulation.h>
#include <spindrift/Version.h>

#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <optional>

namespace py = pybind11;
namespace fs = std::filesystem;
using namespace spindrift;

namespace {

Scene sceneFromDict(const py::dict& d, const std::string& baseDir)
{
    const std::string text = py::module_::import("json").attr("dumps")(d).cast<std::string>();
    return parseScene(text, baseDir.empty() ? fs::current_path().string() : baseDir);
}

py::dict sceneToDict(const Scene& scene)
{
    return py::module_::import("json").attr("loads")(sceneToJson(scene));
}

/// The report.json entry of @a frame in @a dir (an empty dict if the report has none).
py::dict reportEntry(const std::string& dir, int frame)
{
    std::ifstream in(fs::path(dir) / "report.json");
    const std::string text((std::istreambuf_iterator<char>(in)), {});
    if (text.empty()) return py::dict();
    py::dict report = py::module_::import("json").attr("loads")(text);
    if (!report.contains("frames")) return py::dict();
    for (auto entry : report["frames"])
        if (entry["frame"].cast<int>() == frame) return entry.cast<py::dict>();
    return py::dict();
}

/// run(): the frame callback's answer or exception, handed from the writer thread to the caller.
struct RunControl {
    std::atomic<bool> stop{false};
    std::optional<py::error_already_set> error;
    bool stoppedByCallback = false;
};

py::dict run(const Scene& sceneIn, const std::string& out, int frames, bool resume,
             const std::optional<py::function>& onFrame)
{
    Scene scene = sceneIn;
    RunControl control;
    RunOptions options;
    options.outDir = out;
    options.frames = frames;
    options.resume = resume;
    options.interrupt = &control.stop;
    const std::string dir = out.empty() ? scene.output.dir : out;
    // Each substep: a Ctrl-C waiting in Python stops the run.
    options.onProgress = [&](int, int, int, double) {
        py::gil_scoped_acquire gil;
        if (PyErr_CheckSignals() != 0) {
            control.error.emplace();
            control.stop = true;
        }
    };
    int lastWritten = 0; // the frames the writer published, whether or not a stop came first
    options.onFrame = [&](const FrameStats& stats, const std::string& path) {
        lastWritten = stats.frame;
        if (!onFrame) return;
        py::gil_scoped_acquire gil;
        if (control.stop) return;
        try {
            const py::object answer = (*onFrame)(stats.frame, reportEntry(dir, stats.frame), path);
            if (!answer.is_none() && !answer.cast<bool>()) {
                control.stoppedByCallback = true;
                control.stop = true;
            }
        } catch (py::error_already_set& e) {
            control.error.emplace(std::move(e));
            control.stop = true;
        }
    };
    RunResult result;
    bool stopped = false;
    {
        py::gil_scoped_release release;
        try {
            result = runScene(scene, options);
        } catch (const Interrupted&) {
            stopped = true;
        }
    }
    if (control.error) throw std::move(*control.error);
    py::dict r;
    r["out_dir"] = dir;
    r["stopped"] = stopped || control.stoppedByCallback;
    r["contact_sheet"] = result.contactSheet;
    const int last = std::max(result.lastFrame, lastWritten);
    r["last_frame"] = last;
    return r;
}

py::dict gridArray(const std::string& path, const std::string& name)
{
    // Which kind it is, from the file's metadata: points grids come as columns.
    for (const auto& [n, type] : listGrids(path))
        if (n == name && type.rfind("Tree_ptdataidx", 0) == 0) {
            const PointColumns c = readPoints(path, name);
            const py::ssize_t count = py::ssize_t(c.id.size());
            py::array_t<float> P({count, py::ssize_t(3)}), v({count, py::ssize_t(3)});
            for (py::ssize_t i = 0; i < count; ++i)
                for (int a = 0; a < 3; ++a) {
                    P.mutable_at(i, a) = c.position[size_t(i)][size_t(a)];
                    v.mutable_at(i, a) = c.velocity[size_t(i)][size_t(a)];
                }
            py::dict d;
            d["P"] = P;
            d["v"] = v;
            d["pscale"] = py::array_t<float>(count, c.pscale.data());
            d["id"] = py::array_t<int64_t>(count, c.id.data());
            d["age"] = py::array_t<float>(count, c.age.data());
            return d;
        }
    const DenseGrid g = readDenseGrid(path, name);
    std::vector<py::ssize_t> shape(g.dim.begin(), g.dim.end());
    if (g.components > 1) shape.push_back(g.components);
    py::array_t<float> array(shape);
    std::copy(g.values.begin(), g.values.end(), array.mutable_data());
    py::dict d;
    d["array"] = array;
    d["index_min"] = py::make_tuple(g.indexMin[0], g.indexMin[1], g.indexMin[2]);
    d["origin"] = py::make_tuple(g.origin[0], g.origin[1], g.origin[2]);
    d["voxel_size"] = g.voxelSize;
    d["grid_class"] = g.gridClass;
    return d;
}

} // namespace

PYBIND11_MODULE(spindrift, m)
{
    m.doc() = "Spindrift: particle level set liquid with diffuse SPH spray, on OpenVDB";
    m.attr("__version__") = version();
    py::register_exception<InputError>(m, "InputError", PyExc_ValueError);
    py::register_exception<SimulationError>(m, "SimulationError", PyExc_RuntimeError);

    py::class_<Scene>(m, "Scene", "A resolved scene (every default filled in, paths absolute)")
        .def_readonly("name", &Scene::name)
        .def_property_readonly("output_dir", [](const Scene& s) { return s.output.dir; })
        .def_property_readonly("frames", [](const Scene& s) { return s.time.frames; })
        .def_property_readonly("fps", [](const Scene& s) { return s.time.fps; })
        .def_property_readonly("voxel_size", [](const Scene& s) { return s.domain.voxelSize; })
        .def("to_dict", &sceneToDict, "The resolved scene as a dict (scene_from_dict reads it)")
        .def("__repr__", [](const Scene& s) {
            return "<spindrift.Scene '" + s.name + "', " + std::to_string(s.time.frames) +
                   " frames>";
        });

    m.def("load_scene", &loadScene, py::arg("path"), "Read a scene file (JSON)");
    m.def("scene_from_dict", &sceneFromDict, py::arg("scene"), py::arg("base_dir") = "",
          "A scene from a dict of the file's keys; relative paths resolve against base_dir "
          "(default: the working folder)");
    m.def("run", &run, py::arg("scene"), py::arg("out") = "", py::arg("frames") = 0,
          py::arg("resume") = false, py::arg("on_frame") = py::none(),
          "Run a scene, writing its cache. on_frame(frame, report_entry, path) is called after "
          "each frame's file is in place; returning False stops the run (finished frames stay). "
          "Returns {out_dir, last_frame, stopped, contact_sheet}.");
    m.def("read_grid", &gridArray, py::arg("path"), py::arg("name"),
          "A frame's grid: float and vec3 grids as {array (numpy, [i, j, k] over the active "
          "bounding box), index_min, origin (world position of array[0, 0, 0]), voxel_size, "
          "grid_class}; points grids as {P, v, pscale, id, age}");
    m.def("grid_names", &listGrids, py::arg("path"), "[(name, type)] of a VDB file's grids");
}
