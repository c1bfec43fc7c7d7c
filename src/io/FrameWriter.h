// SPDX-License-Identifier: Apache-2.0
/// @file FrameWriter.h
/// @brief Publishes a run's finished frames on a thread of its own while the next frame runs.
///
/// Compressing and writing a frame's cache and checkpoint is serial work (the checkpoint's
/// LZ4 most of it): done in line it left a core idle for 0.1-0.3 s a frame. Jobs run one at a
/// time in the order given. At most one is outstanding: submit() first waits for the one
/// before, so the copies a job holds (one frame's grids) are all the memory this costs.
#pragma once

#include <condition_variable>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>

namespace spindrift {

class FrameWriter {
public:
    FrameWriter();
    /// Finishes the job in hand (a frame already computed is still published). Never throws: an
    /// error no submit() or finish() reported is dropped (the run is failing already).
    ~FrameWriter();
    FrameWriter(const FrameWriter&) = delete;
    FrameWriter& operator=(const FrameWriter&) = delete;

    /// Wait for the job before (rethrowing its error, after which nothing more runs), then
    /// hand @a job to the writer's thread.
    void submit(std::function<void()> job);
    /// Wait for the last job; rethrow its error.
    void finish();

private:
    void loop();
    void waitIdle(std::unique_lock<std::mutex>& lock);

    std::mutex mMutex;
    std::condition_variable mChanged;
    std::function<void()> mJob; ///< the job handed over, not yet taken by the thread
    bool mBusy = false;         ///< the thread is running a job
    bool mStop = false;
    std::exception_ptr mError;
    std::thread mThread; ///< last: started once the members above exist
};

} // namespace spindrift
