// Exit codes of every shadeval command. When several apply, the most severe wins in the
// order usage/input error > external renderer failure > comparison failure > ok.
#pragma once

namespace shadeval {

enum ExitCode : int {
    kExitOk = 0,
    kExitComparisonFailed = 1,
    kExitUsageOrInput = 2,
    kExitRendererFailed = 3,
};

// Combine the outcomes of several steps by the precedence above.
inline int worst_exit(int a, int b) {
    auto rank = [](int c) {
        return c == kExitUsageOrInput       ? 3
               : c == kExitRendererFailed   ? 2
               : c == kExitComparisonFailed ? 1
                                            : 0;
    };
    return rank(a) >= rank(b) ? a : b;
}

}  // namespace shadeval
