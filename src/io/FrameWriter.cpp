// SPDX-License-Identifier: Apache-2.0
#include "io/FrameWriter.h"

#include <utility>

namespace spindrift {

FrameWriter::FrameWriter() : mThread([this] { loop(); }) {}

FrameWriter::~FrameWriter()
{
    {
        std::unique_lock<std::mutex> lock(mMutex);
        waitIdle(lock);
        mStop = true;
    }
    mChanged.notify_all();
    mThread.join();
}

void FrameWriter::waitIdle(std::unique_lock<std::mutex>& lock)
{
    mChanged.wait(lock, [this] { return !mJob && !mBusy; });
}

void FrameWriter::submit(std::function<void()> job)
{
    {
        std::unique_lock<std::mutex> lock(mMutex);
        waitIdle(lock);
        if (mError) std::rethrow_exception(mError);
        mJob = std::move(job);
    }
    mChanged.notify_all();
}

void FrameWriter::finish()
{
    std::unique_lock<std::mutex> lock(mMutex);
    waitIdle(lock);
    if (mError) std::rethrow_exception(mError);
}

void FrameWriter::loop()
{
    std::unique_lock<std::mutex> lock(mMutex);
    for (;;) {
        mChanged.wait(lock, [this] { return mStop || mJob; });
        if (!mJob) return; // stopped, and idle
        std::function<void()> job = std::move(mJob);
        mJob = nullptr;
        mBusy = true;
        lock.unlock();
        std::exception_ptr error;
        try {
            job();
        } catch (...) {
            error = std::current_exception();
        }
        job = nullptr; // the frame's copies go before the next frame's arrive
        lock.lock();
        if (error && !mError) mError = error;
        mBusy = false;
        mChanged.notify_all();
    }
}

} // namespace spindrift
