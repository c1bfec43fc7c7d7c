// SPDX-License-Identifier: Apache-2.0
/// @file SprayPost.cpp
/// @brief `spindrift spray`: the one-way spray pass over the frames of a finished cache.
#include <spindrift/SprayPost.h>

#include <spindrift/Cache.h>
#include <spindrift/Simulation.h>

#include "sph/OneWay.h"

#include <openvdb/io/File.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tree/LeafManager.h>

#include <filesystem>

namespace spindrift {

using namespace openvdb;
namespace fs = std::filesystem;

namespace {

/// MAC faces from a cell-centred velocity: each face is the mean of its two cells.
Vec3fGrid::Ptr facesFromCells(const Vec3fGrid& cells)
{
    Vec3fGrid::Ptr mac = Vec3fGrid::create(Vec3f(0.0f));
    mac->setTransform(cells.transform().copy());
    mac->setGridClass(GRID_STAGGERED);
    mac->tree().topologyUnion(cells.tree());
    tools::dilateActiveValues(mac->tree(), 1, tools::NN_FACE, tools::IGNORE_TILES);
    tree::LeafManager<Vec3fTree> leaves(mac->tree());
    leaves.foreach([&](Vec3fTree::LeafNodeType& leaf, size_t) {
        auto acc = cells.getConstAccessor();
        for (auto it = leaf.beginValueOn(); it; ++it) {
            const Coord c = it.getCoord();
            const Vec3f hi = acc.getValue(c);
            Vec3f u;
            for (int a = 0; a < 3; ++a) {
                Coord lo = c;
                lo[a] -= 1;
                u[a] = 0.5f * (hi[a] + acc.getValue(lo)[a]);
            }
            it.setValue(u);
        }
    });
    return mac;
}

struct FrameFields {
    FloatGrid::Ptr surface;
    Vec3fGrid::Ptr velocity;
};

FrameFields readFrame(const std::string& path, double voxelSize)
{
    FrameFields f;
    io::File file(path);
    try {
        file.open(false);
    } catch (const std::exception& e) {
        throw InputError("spray: cannot read " + path + " (" + e.what() + ")");
    }
    if (!file.hasGrid("surface"))
        throw InputError("spray: " + path + " has no \"surface\" grid (the cache needs the "
                         "surface channel)");
    f.surface = gridPtrCast<FloatGrid>(file.readGrid("surface"));
    if (file.hasGrid("vel_mac")) {
        f.velocity = gridPtrCast<Vec3fGrid>(file.readGrid("vel_mac"));
    } else if (file.hasGrid("vel")) {
        Vec3fGrid::Ptr cells = gridPtrCast<Vec3fGrid>(file.readGrid("vel"));
        if (cells) f.velocity = facesFromCells(*cells);
    }
    file.close();
    if (!f.surface) throw InputError("spray: " + path + ": \"surface\" is not a float grid");
    if (!f.velocity)
        throw InputError("spray: " + path + " has no \"vel_mac\" or \"vel\" vector grid (the "
                         "cache needs a velocity channel)");
    const double dx = f.surface->voxelSize()[0];
    if (std::abs(dx - voxelSize) > 1e-6 * voxelSize)
        throw InputError("spray: " + path + " has voxel size " + std::to_string(dx) +
                         " m, the scene's domain.voxel_size is " + std::to_string(voxelSize) +
                         " m (a cache of another scene?)");
    return f;
}

} // namespace

Scene sprayPostScene(const Scene& scene)
{
    Scene s = scene;
    s.spray.coupling = SpraySpec::Coupling::OneWay;
    s.spray.conversion.on = false;
    if (!s.spray.surfaceEmission.given) s.spray.surfaceEmission.enabled = true;
    return s;
}

SprayPostResult runSprayPost(const Scene& original, const SprayPostOptions& options)
{
    const Scene scene = sprayPostScene(original);
    SprayPostResult result;
    result.outDir = options.outDir.empty() ? options.cacheDir : options.outDir;
    if (!fs::is_directory(options.cacheDir))
        throw InputError("spray: cache folder " + options.cacheDir + " does not exist");
    int last = 0;
    while (fs::exists(framePath(options.cacheDir, scene.name, last + 1))) ++last;
    if (last == 0)
        throw InputError("spray: no frames of scene \"" + scene.name + "\" in " +
                         options.cacheDir + " (expected " +
                         framePath(options.cacheDir, scene.name, 1) + ")");
    std::error_code ec;
    fs::create_directories(result.outDir, ec);
    if (ec) throw InputError("spray: cannot create " + result.outDir + " (" + ec.message() + ")");

    SimState state = makeInitialState(scene);
    sph::OneWaySpray pass(scene);
    std::function<bool()> interrupted;
    if (options.interrupt) interrupted = [&] { return options.interrupt->load(); };
    // Frame k of the cache is the state at t = (k - 1) / fps (Simulation.h's clock): frame 1 is
    // the start, and the spray reaches frame k's time moved by frame k's fields, as in the run.
    for (int k = 1; k <= last; ++k) {
        const int done = k - cacheFrame(0);
        if (done > 0) {
            FrameFields f =
                readFrame(framePath(options.cacheDir, scene.name, k), scene.domain.voxelSize);
            SimState view = sph::oneWayView(state, f.surface, f.velocity);
            view.time = double(done - 1) / scene.time.fps;
            try {
                pass.advance(view, double(done) / scene.time.fps, interrupted);
            } catch (...) {
                sph::moveBack(view, state);
                throw;
            }
            sph::moveBack(view, state);
        }
        state.time = double(done) / scene.time.fps;
        state.frame = done;
        writeSprayFrame(scene, state, k, result.outDir);
        result.frames = k;
        if (options.onFrame)
            options.onFrame(k, last, state.spray.size(),
                            sprayFramePath(result.outDir, scene.name, k));
    }
    return result;
}

} // namespace spindrift
