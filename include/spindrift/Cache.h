// SPDX-License-Identifier: Apache-2.0
/// @file Cache.h
/// @brief The per-frame VDB cache renderers read, and the checkpoint `--resume` continues from.
///
/// Every file is written to a hidden temporary name in the same folder and renamed into place,
/// so a killed run never leaves a partial `*.vdb`.
#pragma once

#include <spindrift/SimState.h>

#include <memory>
#include <string>

namespace spindrift {

/// `DIR/<name>.<FFFF>.vdb`, 4-digit padding, first frame 0001.
std::string framePath(const std::string& dir, const std::string& name, int frame);
/// `DIR/checkpoint.vdb`: the full state after the last complete frame.
std::string checkpointPath(const std::string& dir);

/// One cache or checkpoint file's grids and metadata, copied out of a state. write() shares
/// nothing with the state, so it may run on another thread while the simulation goes on.
class VdbFileCopy {
public:
    struct Contents;
    explicit VdbFileCopy(std::shared_ptr<const Contents> contents);
    const std::string& path() const;
    /// Write to a hidden temporary beside path(), then rename it into place.
    void write() const;

private:
    std::shared_ptr<const Contents> mContents;
};

/// The scene's output channels of @a state as frame @a state.frame in @a dir.
VdbFileCopy copyFrame(const Scene& scene, const SimState& state, const std::string& dir);
/// Write the scene's output channels of @a state as frame @a state.frame into @a dir, and the
/// surface mesh if output.mesh asks for one.
void writeFrame(const Scene& scene, const SimState& state, const std::string& dir);

/// `DIR/<name>.<FFFF>.ply` or `.obj` (output.mesh): the surface as a mesh.
std::string meshFramePath(const std::string& dir, const std::string& name, int frame,
                          OutputSpec::Mesh format);
/// Write the closed surface of @a state as a mesh (OpenVDB's volume-to-mesh, triangles and
/// quads): binary PLY with per-vertex velocity `vx vy vz` (m/s), or OBJ (positions only).
void writeSurfaceMesh(const Scene& scene, const SimState& state, const std::string& dir);

/// `DIR/<name>_spray.<FFFF>.vdb`: the spray of `spindrift spray` (post-process) for one frame.
std::string sprayFramePath(const std::string& dir, const std::string& name, int frame);
/// Write @a state.spray (points grid `spray`) and the SPH density (`sph_density`) as frame
/// @a frame into @a dir.
void writeSprayFrame(const Scene& scene, const SimState& state, int frame, const std::string& dir);

/// The exact state (float precision, all grids) after frame @a state.frame, as the checkpoint.
VdbFileCopy copyCheckpoint(const Scene& scene, const SimState& state, const std::string& dir);
/// Write copyCheckpoint's file.
void writeCheckpoint(const Scene& scene, const SimState& state, const std::string& dir);

/// Read the checkpoint in @a dir. Throws InputError if it is missing, unreadable or was written
/// for a different scene (the fingerprint ignores time.frames and output settings).
SimState readCheckpoint(const Scene& scene, const std::string& dir);

/// Remove temporaries left by a killed run.
void removeStaleTemporaries(const std::string& dir);

/// A fingerprint of everything in the scene that changes the simulated result.
std::string sceneFingerprint(const Scene& scene);

} // namespace spindrift
