// SPDX-License-Identifier: Apache-2.0
#include <spindrift/FrameData.h>

#include <spindrift/Scene.h>

#include "io/PointsIO.h"

#include <openvdb/io/File.h>
#include <openvdb/points/PointDataGrid.h>
#include <openvdb/tools/Dense.h>

#include <filesystem>

namespace spindrift {

using namespace openvdb;

namespace {

GridBase::Ptr readGrid(const std::string& path, const std::string& name)
{
    openvdb::initialize();
    if (!std::filesystem::exists(path)) throw InputError(path + ": no such file");
    try {
        io::File file(path);
        file.open(false);
        if (!file.hasGrid(name)) {
            std::string names;
            for (auto it = file.beginName(); it != file.endName(); ++it)
                names += (names.empty() ? "" : ", ") + it.gridName();
            throw InputError(path + ": no grid \"" + name + "\" (it has " + names + ")");
        }
        GridBase::Ptr grid = file.readGrid(name);
        file.close();
        return grid;
    } catch (const openvdb::Exception& e) {
        throw InputError(path + ": " + e.what());
    }
}

template<typename GridT>
DenseGrid dense(const GridT& grid, int components)
{
    DenseGrid d;
    d.components = components;
    d.gridClass = GridBase::gridClassToString(grid.getGridClass());
    d.voxelSize = grid.voxelSize()[0];
    const CoordBBox box = grid.evalActiveVoxelBoundingBox();
    if (box.empty()) return d;
    const Vec3d origin = grid.indexToWorld(box.min());
    for (int a = 0; a < 3; ++a) {
        d.indexMin[size_t(a)] = box.min()[a];
        d.dim[size_t(a)] = box.dim()[a];
        d.origin[size_t(a)] = origin[a];
    }
    d.values.resize(size_t(box.volume()) * size_t(components));
    using ValueT = typename GridT::ValueType;
    tools::Dense<ValueT, tools::LayoutZYX> out(box, reinterpret_cast<ValueT*>(d.values.data()));
    tools::copyToDense(grid, out);
    return d;
}

} // namespace

std::vector<std::pair<std::string, std::string>> listGrids(const std::string& path)
{
    openvdb::initialize();
    if (!std::filesystem::exists(path)) throw InputError(path + ": no such file");
    std::vector<std::pair<std::string, std::string>> out;
    try {
        io::File file(path);
        file.open(false);
        const GridPtrVecPtr grids = file.readAllGridMetadata();
        for (const auto& g : *grids) out.emplace_back(g->getName(), g->type());
        file.close();
    } catch (const openvdb::Exception& e) {
        throw InputError(path + ": " + e.what());
    }
    return out;
}

DenseGrid readDenseGrid(const std::string& path, const std::string& name)
{
    const GridBase::Ptr g = readGrid(path, name);
    if (auto f = GridBase::grid<FloatGrid>(g)) return dense(*f, 1);
    if (auto v = GridBase::grid<Vec3fGrid>(g)) return dense(*v, 3);
    throw InputError(path + ": grid \"" + name + "\" is a " + g->type() +
                     " (float and vec3s grids are read as arrays, points grids as points)");
}

PointColumns readPoints(const std::string& path, const std::string& name)
{
    const GridBase::Ptr g = readGrid(path, name);
    const auto grid = GridBase::grid<points::PointDataGrid>(g);
    if (!grid)
        throw InputError(path + ": grid \"" + name + "\" is a " + g->type() + ", not points");
    const ParticleSet s = fromPointsGrid(*grid);
    PointColumns c;
    for (size_t i = 0; i < s.size(); ++i) {
        c.position.push_back({s.position[i][0], s.position[i][1], s.position[i][2]});
        c.velocity.push_back({s.velocity[i][0], s.velocity[i][1], s.velocity[i][2]});
    }
    c.pscale = s.radius;
    c.age = s.age;
    c.id = s.id;
    return c;
}

} // namespace spindrift
