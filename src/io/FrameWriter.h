// SPDX-License-Identifier: Apache-2.0
/// @file FrameWriter.h
/// @brief Publishes a run's finished frames on a thread of its own while the next frame runs.
///
/// Compressing and writing a frame's cache and checkpoint is serial work: done in line it left
/// a core idle for 0.1-0.3 s a frame. Jobs run one at a time in the order given. At most one
/// is outstanding: submit() first waits for the one before, so the copies a job holds (one
/// frame's grids) are all the memory this costs.
#pragma once

#include <exception>
#include <functional>
#include <future>

namespace spindrift {

class FrameWriter {
public:
    FrameWriter() = default;
    /// Waits for the job in hand (a frame already computed is still published). Never throws:
    /// an error no submit() or finish() reported is dropped (the run is failing already).
    ~FrameWriter() = default; // a std::async future waits for its thread when destroyed
    FrameWriter(const FrameWriter&) = delete;
    FrameWriter& operator=(const FrameWriter&) = delete;

    /// Wait for the job before (rethrowing its error, after which nothing more runs), then
    /// start @a job on a thread of its own.
    void submit(std::function<void()> job);
    /// Wait for the last job; rethrow its error (every call, once one failed).
    void finish();

private:
    std::future<void> mPending;
    std::exception_ptr mError;
};

} // namespace spindrift
