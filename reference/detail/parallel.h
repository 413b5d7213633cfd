// The set-up's parallel steps (BVH halves, grids, grid faces) through one switch: a render
// asked for one thread runs them in a plain loop on the calling thread and never starts
// oneTBB. Its first use in a process costs 3-8 ms here (the arena and its scheduler), more
// than the whole set-up of a small scene, and buys nothing on one thread.
#pragma once

#include <cstddef>

#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

namespace shadeval::detail {

// True on this thread while a SerialScope is alive (a one-thread render's set-up).
inline bool& serial_flag() {
    thread_local bool serial = false;
    return serial;
}

// Makes the steps below serial on this thread for its lifetime.
class SerialScope {
  public:
    explicit SerialScope(bool serial) : previous_(serial_flag()) {
        serial_flag() = serial || previous_;
    }
    ~SerialScope() { serial_flag() = previous_; }
    SerialScope(const SerialScope&) = delete;
    SerialScope& operator=(const SerialScope&) = delete;

  private:
    bool previous_;
};

// body(i) for i in [begin, end): in parallel, or in order on this thread under SerialScope.
template <typename Index, typename Body>
void parallel_for_each_index(Index begin, Index end, const Body& body) {
    if (serial_flag()) {
        for (Index i = begin; i < end; ++i) body(i);
        return;
    }
    tbb::parallel_for(begin, end, body);
}

// a() and b(), side by side, or one after the other under SerialScope.
template <typename A, typename B>
void parallel_pair(const A& a, const B& b) {
    if (serial_flag()) {
        a();
        b();
        return;
    }
    tbb::parallel_invoke(a, b);
}

}  // namespace shadeval::detail
