// SPDX-License-Identifier: Apache-2.0
#include <spindrift/Assets.h>

#include <openvdb/tools/Diagnostics.h>
#include <openvdb/tools/FastSweeping.h>
#include <openvdb/tools/GridTransformer.h>

#include <filesystem>
#include <sstream>

namespace spindrift {

using namespace openvdb;

namespace {

std::string fieldOf(const ShapeSpec& s, const char* key) { return s.jsonPath + "." + key; }

/// Open the asset's file, failing with one line that names the scene field and the file.
std::unique_ptr<io::File> openAsset(const ShapeSpec& shape)
{
    openvdb::initialize();
    std::error_code ec;
    if (!std::filesystem::is_regular_file(shape.file, ec))
        throw InputError(fieldOf(shape, "file") + ": no such file " + shape.file);
    auto file = std::make_unique<io::File>(shape.file);
    try {
        file->open(/*delayLoad=*/false);
    } catch (const std::exception& e) {
        throw InputError(fieldOf(shape, "file") + ": cannot read VDB file " + shape.file + " (" +
                         e.what() + ")");
    }
    if (!file->hasGrid(shape.grid)) {
        std::ostringstream names;
        for (auto it = file->beginName(); it != file->endName(); ++it)
            names << (it == file->beginName() ? "" : ", ") << '"' << *it << '"';
        throw InputError(fieldOf(shape, "grid") + ": no grid named \"" + shape.grid + "\" in " +
                         shape.file + " (it has " +
                         (names.str().empty() ? std::string("no grids") : names.str()) + ")");
    }
    return file;
}

/// Refuse grids that cannot become a level set.
void checkGridKind(const ShapeSpec& shape, const GridBase& grid)
{
    const std::string where = fieldOf(shape, "grid") + ": grid \"" + shape.grid + "\" in " +
                              shape.file;
    if (!grid.isType<FloatGrid>())
        throw InputError(where + " holds " + grid.valueType() +
                         " values; expected a float level set or fog volume");
    const GridClass cls = grid.getGridClass();
    if (cls != GRID_LEVEL_SET && cls != GRID_FOG_VOLUME)
        throw InputError(where + " has class \"" + GridBase::gridClassToString(cls) +
                         "\"; expected a level set or a fog volume");
    if (!grid.hasUniformVoxels())
        throw InputError(where + " has non-uniform voxels; expected cubic voxels");
}

} // namespace

AssetInfo inspectAsset(const ShapeSpec& shape)
{
    auto file = openAsset(shape);
    GridBase::Ptr meta = file->readGridMetadata(shape.grid);
    checkGridKind(shape, *meta);
    AssetInfo info;
    info.gridClass = GridBase::gridClassToString(meta->getGridClass());
    info.voxelSize = meta->voxelSize()[0];
    if (auto m = meta->getMetadata<Int64Metadata>(GridBase::META_FILE_VOXEL_COUNT))
        info.activeVoxels = Index64(m->value());
    auto lo = meta->getMetadata<Vec3IMetadata>(GridBase::META_FILE_BBOX_MIN);
    auto hi = meta->getMetadata<Vec3IMetadata>(GridBase::META_FILE_BBOX_MAX);
    if (lo && hi) {
        const Vec3i a = lo->value(), b = hi->value();
        info.worldBounds = meta->transform().indexToWorld(
            CoordBBox(Coord(a[0], a[1], a[2]), Coord(b[0], b[1], b[2])));
    }
    return info;
}

FloatGrid::Ptr loadLevelSetAsset(const ShapeSpec& shape, const math::Transform& xform,
                                 float halfWidth)
{
    auto file = openAsset(shape);
    GridBase::Ptr base = file->readGrid(shape.grid);
    checkGridKind(shape, *base);
    FloatGrid::Ptr src = gridPtrCast<FloatGrid>(base);

    tools::Diagnose<FloatGrid> diagnose(*src);
    tools::CheckFinite<FloatGrid, FloatGrid::ValueAllCIter> finite;
    if (!diagnose.check(finite, /*makeMask=*/false, /*checkVoxels=*/true, /*checkTiles=*/true,
                        /*checkBackground=*/true).empty())
        throw InputError(fieldOf(shape, "grid") + ": grid \"" + shape.grid + "\" in " +
                         shape.file + " contains NaN or infinite values");

    if (src->getGridClass() == GRID_FOG_VOLUME) {
        // A density asset: its 0.5 iso-surface is the shape.
        src = tools::fogToSdf(*src, 0.5f);
        src->setGridClass(GRID_LEVEL_SET);
    }
    const double dx = xform.voxelSize()[0];
    FloatGrid::Ptr out = FloatGrid::create(float(halfWidth * dx));
    out->setTransform(xform.copy());
    out->setGridClass(GRID_LEVEL_SET);
    // Level sets are rebuilt (not just interpolated) into the target's band.
    tools::resampleToMatch<tools::BoxSampler>(*src, *out);
    return out;
}

} // namespace spindrift
