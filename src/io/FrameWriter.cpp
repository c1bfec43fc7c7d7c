// SPDX-License-Identifier: Apache-2.0
#include "io/FrameWriter.h"

#include <utility>

namespace spindrift {

void FrameWriter::submit(std::function<void()> job)
{
    finish();
    mPending = std::async(std::launch::async, std::move(job));
}

void FrameWriter::finish()
{
    if (mPending.valid()) {
        try {
            mPending.get();
        } catch (...) {
            mError = std::current_exception();
        }
    }
    if (mError) std::rethrow_exception(mError);
}

} // namespace spindrift
