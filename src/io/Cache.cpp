// SPDX-License-Identifier: Apache-2.0
#include <spindrift/Cache.h>

#include <spindrift/Simulation.h>
#include <spindrift/Version.h>

#include "core/Fields.h"
#include "core/Ocean.h"
#include "io/ClosedSurface.h"
#include "io/FarField.h"
#include "io/MeshOut.h"
#include "io/PointsIO.h"

#include <openvdb/io/File.h>
#include <openvdb/tree/LeafManager.h>

#include <cstdio>
#include <filesystem>
#include <functional>
#include <sstream>

namespace spindrift {

using namespace openvdb;
namespace fs = std::filesystem;

std::string framePath(const std::string& dir, const std::string& name, int frame)
{
    char num[16];
    std::snprintf(num, sizeof(num), "%04d", frame);
    return (fs::path(dir) / (name + "." + num + ".vdb")).string();
}

std::string sprayFramePath(const std::string& dir, const std::string& name, int frame)
{
    return framePath(dir, name + "_spray", frame);
}

std::string checkpointPath(const std::string& dir)
{
    return (fs::path(dir) / "checkpoint.vdb").string();
}

std::string sceneFingerprint(const Scene& scene)
{
    Scene s = scene;
    s.time.frames = 1;  // extending a run must not invalidate its checkpoint
    s.liquid.volumeControl.maxError = 0;  // the guard stops a run; raising it must resume it
    s.output = OutputSpec();
    s.sourceFile.clear();
    s.baseDir.clear();
    char hex[32];
    std::snprintf(hex, sizeof(hex), "%016zx", std::hash<std::string>{}(sceneToJson(s)));
    return hex;
}

namespace {

/// Write @a grids to a temporary beside @a path, then rename: readers see all or nothing.
void writeAtomically(const std::string& path, const GridCPtrVec& grids, const MetaMap& meta,
                     uint32_t compression)
{
    const fs::path target(path);
    const fs::path tmp = target.parent_path() / ("." + target.filename().string() + ".tmp");
    {
        io::File file(tmp.string());
        file.setCompression(compression);
        file.write(grids, meta);
        file.close();
    }
    std::error_code ec;
    fs::rename(tmp, target, ec);
    if (ec) throw SimulationError("cannot write " + path + ": " + ec.message());
}

uint32_t compressionFlags(OutputSpec::Compression c)
{
    switch (c) {
    case OutputSpec::Compression::Blosc: return io::COMPRESS_BLOSC | io::COMPRESS_ACTIVE_MASK;
    case OutputSpec::Compression::Zip: return io::COMPRESS_ZIP | io::COMPRESS_ACTIVE_MASK;
    case OutputSpec::Compression::None: return io::COMPRESS_ACTIVE_MASK;
    }
    return io::COMPRESS_BLOSC;
}

MetaMap fileMetadata(const Scene& scene, const SimState& state)
{
    MetaMap meta;
    // The frame's number on the one clock (Simulation.h's cacheFrame: 1 is the start, t = 0).
    meta.insertMeta("frame", Int32Metadata(cacheFrame(state.frame)));
    meta.insertMeta("time", DoubleMetadata(state.time));
    meta.insertMeta("fps", DoubleMetadata(scene.time.fps));
    meta.insertMeta("voxel_size", DoubleMetadata(state.voxelSize()));
    meta.insertMeta("solver_version", StringMetadata(std::string("spindrift ") + version()));
    meta.insertMeta("scene_name", StringMetadata(scene.name));
    // The world corner of the domain's cells: domain.min, or where domain.follow moved it.
    const Window w = windowOf(state);
    meta.insertMeta("window_min", Vec3DMetadata(Vec3d(w.min[0], w.min[1], w.min[2])));
    return meta;
}

/// Cell-centred velocity for renderers: each component is the mean of the cell's two faces.
Vec3fGrid::Ptr cellCentredVelocity(const SimState& s)
{
    Vec3fGrid::Ptr out = Vec3fGrid::create(Vec3f(0.0f));
    out->setTransform(s.xform->copy());
    out->setName("vel");
    out->setGridClass(GRID_UNKNOWN);
    out->setVectorType(VEC_CONTRAVARIANT_RELATIVE);
    out->tree().topologyUnion(s.velocity->tree());
    tree::LeafManager<Vec3fTree> leaves(out->tree());
    leaves.foreach([&](Vec3fTree::LeafNodeType& leaf, size_t) {
        tree::ValueAccessor<const Vec3fTree> mac(s.velocity->tree());
        for (auto it = leaf.beginValueOn(); it; ++it) {
            const Coord ijk = it.getCoord();
            if (!s.inDomain(ijk)) { leaf.setValueOff(it.pos(), Vec3f(0.0f)); continue; }
            const Vec3f lo = mac.getValue(ijk);
            it.setValue(Vec3f(0.5f * (lo[0] + mac.getValue(ijk.offsetBy(1, 0, 0))[0]),
                              0.5f * (lo[1] + mac.getValue(ijk.offsetBy(0, 1, 0))[1]),
                              0.5f * (lo[2] + mac.getValue(ijk.offsetBy(0, 0, 1))[2])));
        }
    });
    return out;
}

/// W / n_t as a fog volume: 1 where the particles sit at their target density.
FloatGrid::Ptr sphDensity(const Scene& scene, const SimState& state)
{
    FloatGrid::Ptr g = state.sph.weight->deepCopy();
    const float scale = float(1.0 / scene.spray.targetParticlesPerCell);
    for (auto it = g->tree().beginLeaf(); it; ++it)
        for (auto v = it->beginValueOn(); v; ++v) v.setValue(*v * scale);
    g->setName("sph_density");
    g->setGridClass(GRID_FOG_VOLUME);
    return g;
}

} // namespace

void writeSprayFrame(const Scene& scene, const SimState& state, int frame, const std::string& dir)
{
    GridPtrVec grids;
    grids.push_back(toPointsGrid(state.spray, *state.xform, "spray",
                                 [](ParticleKind) { return true; }, false, true));
    if (state.sph.weight) grids.push_back(sphDensity(scene, state));
    for (auto& g : grids) g->setCreator(std::string("spindrift ") + version());
    MetaMap m = fileMetadata(scene, state);
    m.insertMeta("frame", Int32Metadata(frame));
    writeAtomically(sprayFramePath(dir, scene.name, frame), GridCPtrVec(grids.begin(), grids.end()),
                    m, compressionFlags(scene.output.compression));
}

struct VdbFileCopy::Contents {
    std::string path;
    GridCPtrVec grids;
    /// Grids that need nothing of the state, made when the file is written (on the writer's
    /// thread, while the next frame runs).
    std::vector<std::function<GridCPtrVec()>> late;
    MetaMap meta;
    uint32_t compression;
};

VdbFileCopy::VdbFileCopy(std::shared_ptr<const Contents> contents) : mContents(std::move(contents))
{
}

const std::string& VdbFileCopy::path() const { return mContents->path; }

void VdbFileCopy::write() const
{
    GridCPtrVec grids = mContents->grids;
    for (const auto& make : mContents->late) {
        const GridCPtrVec more = make();
        grids.insert(grids.end(), more.begin(), more.end());
    }
    writeAtomically(mContents->path, grids, mContents->meta, mContents->compression);
}

namespace {

/// A file's grids, each the file's own copy. (Copying only the particles' arrays here and
/// building their points grids on the writer's thread ran no faster on two cores, and held
/// 17 % more memory at peer128's peak.)
class FileGrids {
public:
    void add(GridBase::Ptr g)
    {
        if (g) mGrids.push_back(std::move(g));
    }
    /// toPointsGrid's grid of the particles of @a set that @a filter accepts.
    void addPoints(const ParticleSet& set, const math::Transform& xform, const std::string& name,
                   const std::function<bool(ParticleKind)>& filter, bool withKind,
                   bool withAge = false)
    {
        add(toPointsGrid(set, xform, name, filter, withKind, withAge));
    }
    /// Grids @a make returns when the file is written.
    void addLate(std::function<GridPtrVec()> make) { mLate.push_back(std::move(make)); }
    /// The file, with @a finish applied to every grid.
    VdbFileCopy file(std::string path, const std::function<void(GridBase&)>& finish,
                     MetaMap meta, uint32_t compression)
    {
        auto c = std::make_shared<VdbFileCopy::Contents>();
        c->path = std::move(path);
        for (const GridBase::Ptr& g : mGrids) {
            finish(*g);
            c->grids.push_back(g);
        }
        for (auto& make : mLate)
            c->late.push_back([make = std::move(make), finish] {
                GridCPtrVec out;
                for (const GridBase::Ptr& g : make()) {
                    finish(*g);
                    out.push_back(g);
                }
                return out;
            });
        c->meta = std::move(meta);
        c->compression = compression;
        return VdbFileCopy(std::move(c));
    }

private:
    GridPtrVec mGrids;
    std::vector<std::function<GridPtrVec()>> mLate;
};

/// output.far_field's grids for the frame at time @a t, and its mesh when output.mesh asks.
GridPtrVec farFieldGrids(const Scene& scene, const Window& window, double t, int frame)
{
    FloatGrid::Ptr ocean = farFieldOcean(scene, window, t);
    if (scene.output.mesh != OutputSpec::Mesh::None) {
        const OceanField sea(firstOcean(scene.liquid));
        writeLevelSetMesh(*ocean, meshFramePath(scene.output.dir, scene.name + "_ocean", frame,
                                                scene.output.mesh),
                          scene.output.mesh,
                          "spindrift far-field sea, frame " + std::to_string(frame),
                          [&](const Vec3s& p) {
                              const Vec3 v = sea.velocity({p[0], p[1], p[2]}, t);
                              return Vec3f(float(v[0]), float(v[1]), float(v[2]));
                          },
                          // The sea beyond the working zone (the surface mesh has that), and
                          // not the walls the open sheet's edges make down into the deep.
                          [&](const Vec3s& c) {
                              const double level = firstOcean(scene.liquid).level;
                              return !inWorkingZone(scene, window, c[0], c[2]) &&
                                     std::abs(c[1] - level - sea.elevation(c[0], c[2], t)) <
                                         0.25 * scene.output.farField.voxelSize;
                          });
    }
    return {ocean, windowMask(scene, window)};
}

template<typename GridT>
typename GridT::Ptr renamedCopy(const GridT& g, const char* name)
{
    typename GridT::Ptr c = g.deepCopy();
    c->setName(name);
    return c;
}

} // namespace

void writeFrame(const Scene& scene, const SimState& state, const std::string& dir)
{
    copyFrame(scene, state, dir).write();
    if (scene.output.mesh != OutputSpec::Mesh::None) writeSurfaceMesh(scene, state, dir);
}

VdbFileCopy copyFrame(const Scene& scene, const SimState& state, const std::string& dir)
{
    const auto all = [](ParticleKind) { return true; };
    FileGrids grids;
    for (const std::string& channel : scene.output.channels) {
        if (channel == "surface") {
            grids.add(closedSurface(state));
        } else if (channel == "vel") {
            grids.add(cellCentredVelocity(state));
        } else if (channel == "vel_mac") {
            grids.add(renamedCopy(*state.velocity, "vel_mac"));
        } else if (channel == "pressure" && state.pressure) {
            grids.add(renamedCopy(*state.pressure, "pressure"));
        } else if (channel == "spray" && scene.spray.enabled()) {
            // With SPH: its particles (one-way: not the level set's ballistic removed markers).
            grids.addPoints(state.spray, *state.xform, channel, all, false, true);
        } else if (channel == "spray" || channel == "bubbles") {
            const ParticleKind k = channel == "spray" ? ParticleKind::Spray : ParticleKind::Bubble;
            grids.addPoints(state.particles, *state.xform, channel,
                            [k](ParticleKind x) { return x == k; }, false, true);
        } else if (channel == "foam") {
            grids.addPoints(state.foam, *state.xform, channel, all, false, true);
        } else if (channel == "mist" && scene.mist.enabled) {
            grids.addPoints(state.mist, *state.xform, channel, all, false, true);
        } else if (channel == "sph_density" && state.sph.weight) {
            grids.add(sphDensity(scene, state));
        } else if (channel == "collider" && state.collider) {
            grids.add(renamedCopy(*state.collider, "collider"));
        }
    }
    if (scene.output.farField.enabled()) {
        auto copy = std::make_shared<const Scene>(scene);
        const Window window = windowOf(state);
        grids.addLate([copy, window, t = state.time, frame = cacheFrame(state.frame)] {
            return farFieldGrids(*copy, window, t, frame);
        });
    }
    const bool half = scene.output.half;
    return grids.file(
        framePath(dir, scene.name, cacheFrame(state.frame)),
        [half](GridBase& g) {
            g.setCreator(std::string("spindrift ") + version());
            // Renderers need the surface exact; velocities and densities survive 16 bits.
            g.setSaveFloatAsHalf(half && g.getName() != "surface");
        },
        fileMetadata(scene, state), compressionFlags(scene.output.compression));
}

void writeCheckpoint(const Scene& scene, const SimState& state, const std::string& dir)
{
    copyCheckpoint(scene, state, dir).write();
}

VdbFileCopy copyCheckpoint(const Scene& scene, const SimState& state, const std::string& dir)
{
    const auto all = [](ParticleKind) { return true; };
    FileGrids grids;
    grids.add(renamedCopy(*state.surface, "surface"));
    grids.add(renamedCopy(*state.velocity, "vel_mac"));
    if (state.pressure) grids.add(renamedCopy(*state.pressure, "pressure"));
    if (state.collider) grids.add(renamedCopy(*state.collider, "collider"));
    if (state.colliderVelocity)
        grids.add(renamedCopy(*state.colliderVelocity, "collider_velocity"));
    grids.addPoints(state.particles, *state.xform, "particles", all, true);
    if (!state.spray.empty()) grids.addPoints(state.spray, *state.xform, "spray_particles", all, true);
    if (!state.foam.empty()) grids.addPoints(state.foam, *state.xform, "foam_particles", all, true);
    // Mist: its particles, and the air with its own (coarser) transform, which keeps its
    // momentum from substep to substep.
    if (!state.mist.empty()) grids.addPoints(state.mist, *state.xform, "mist_particles", all, true);
    if (state.air) grids.add(renamedCopy(*state.air, "air_velocity"));
    MetaMap meta = fileMetadata(scene, state);
    meta.insertMeta("last_reseed_frame", Int32Metadata(state.lastReseedFrame));
    meta.insertMeta("volume_target", DoubleMetadata(state.volumeTarget));
    meta.insertMeta("volume_error_integral", DoubleMetadata(state.volumeErrorIntegral));
    if (scene.mist.enabled) {
        // Kept apart from the points grid, which is not written while no mist exists.
        meta.insertMeta("mist_next_id", Int64Metadata(state.mist.nextId));
        meta.insertMeta("mist_carry", DoubleMetadata(state.mistCarry));
    }
    meta.insertMeta("scene_fingerprint", StringMetadata(sceneFingerprint(scene)));
    std::string carry;
    for (double c : state.sourceCarry) carry += (carry.empty() ? "" : " ") + std::to_string(c);
    meta.insertMeta("source_carry", StringMetadata(carry));
    meta.insertMeta("cells", Vec3IMetadata(Vec3i(state.cells.x(), state.cells.y(),
                                                 state.cells.z())));
    meta.insertMeta("window_shift", Vec3IMetadata(Vec3i(state.shift.x(), state.shift.y(),
                                                        state.shift.z())));
    // Uncompressed: the checkpoint is one file, rewritten every frame, read only to resume,
    // and its LZ4 was most of a frame's writing (peer64's whole run -4.5 % without it, the
    // file 2.4x larger: 48 MB against 20).
    return grids.file(
        checkpointPath(dir), [](GridBase& g) { g.setSaveFloatAsHalf(false); }, std::move(meta),
        io::COMPRESS_ACTIVE_MASK);
}

SimState readCheckpoint(const Scene& scene, const std::string& dir)
{
    openvdb::initialize();
    const std::string path = checkpointPath(dir);
    if (!fs::exists(path))
        throw InputError("--resume: no checkpoint in " + dir + " (nothing to resume)");
    io::File file(path);
    try {
        file.open(false);
    } catch (const std::exception& e) {
        throw InputError("--resume: cannot read " + path + " (" + e.what() + ")");
    }
    MetaMap::Ptr meta = file.getMetadata();
    if (meta->metaValue<std::string>("scene_fingerprint") != sceneFingerprint(scene))
        throw InputError("--resume: " + path + " was written for a different scene or settings; "
                         "run without --resume to start over");
    SimState s;
    s.frame = meta->metaValue<int32_t>("frame") - cacheFrame(0); // frames done
    s.time = meta->metaValue<double>("time");
    const Vec3i c = meta->metaValue<Vec3i>("cells");
    s.cells = Coord(c[0], c[1], c[2]);
    if (auto m = meta->getMetadata<Vec3IMetadata>("window_shift"))
        s.shift = Coord(m->value()[0], m->value()[1], m->value()[2]);
    s.surface = gridPtrCast<FloatGrid>(file.readGrid("surface"));
    s.velocity = gridPtrCast<Vec3fGrid>(file.readGrid("vel_mac"));
    if (file.hasGrid("pressure")) s.pressure = gridPtrCast<FloatGrid>(file.readGrid("pressure"));
    if (file.hasGrid("collider")) s.collider = gridPtrCast<FloatGrid>(file.readGrid("collider"));
    if (file.hasGrid("collider_velocity"))
        s.colliderVelocity = gridPtrCast<Vec3fGrid>(file.readGrid("collider_velocity"));
    s.xform = s.surface->transform().copy();
    s.lastReseedFrame = meta->metaValue<int32_t>("last_reseed_frame");
    s.volumeTarget = meta->metaValue<double>("volume_target");
    s.volumeErrorIntegral = meta->metaValue<double>("volume_error_integral");
    if (file.hasGrid("particles")) {
        s.particles = fromPointsGrid(*gridPtrCast<points::PointDataGrid>(file.readGrid("particles")));
        s.particles.sortByLeaf(*s.xform);
    }
    auto readSet = [&](const char* name, ParticleSet& out) {
        if (!file.hasGrid(name)) return;
        out = fromPointsGrid(*gridPtrCast<points::PointDataGrid>(file.readGrid(name)));
        out.sortByLeaf(*s.xform);
    };
    readSet("spray_particles", s.spray);
    readSet("foam_particles", s.foam);
    readSet("mist_particles", s.mist);
    if (file.hasGrid("air_velocity"))
        s.air = gridPtrCast<Vec3fGrid>(file.readGrid("air_velocity"));
    if (auto m = meta->getMetadata<Int64Metadata>("mist_next_id")) s.mist.nextId = m->value();
    if (auto m = meta->getMetadata<DoubleMetadata>("mist_carry")) s.mistCarry = m->value();
    if (auto m = meta->getMetadata<StringMetadata>("source_carry")) {
        std::istringstream in(m->value());
        for (double c; in >> c;) s.sourceCarry.push_back(c);
    }
    file.close();
    return s;
}

void removeStaleTemporaries(const std::string& dir)
{
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
        const std::string f = entry.path().filename().string();
        if (f.size() > 5 && f[0] == '.' && f.compare(f.size() - 4, 4, ".tmp") == 0)
            fs::remove(entry.path(), ec);
    }
}

} // namespace spindrift
