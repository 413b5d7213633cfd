// measured_exec: runs a program as a child of this small process and writes the child's
// ru_maxrss (wait4) and CPU times into a file, for scale_sweep.
//
//   measured_exec RESULT_FILE PROGRAM [ARGS...]
//
// Why a process of its own: Linux's ru_maxrss of a child includes the pages it shared with
// its parent between fork() and exec() (vfork and posix_spawn too: exec records the old
// address space's high-water mark). Forked from scale_sweep, which maps ~260 libraries
// (about 120 MB resident), a 15 MB POV-Ray run would read as 45 MB; forked from this
// program, which links only the C and C++ runtimes, the floor is about 1-2 MB.
//
// Writes "max_rss_kib N\nuser_s X\nsystem_s Y\n" and exits with the child's exit code (128 +
// the signal when a signal ended it; 127 when PROGRAM cannot be run). The child dies with
// this process (PR_SET_PDEATHSIG) and stays in its process group, so that a timeout that
// kills the group (core/process.h run_process) kills both.
#include <cerrno>
#include <cstdio>
#include <cstring>

#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

int main(int argc, char** argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: measured_exec RESULT_FILE PROGRAM [ARGS...]\n");
        return 2;
    }
    const pid_t parent = ::getpid();
    const pid_t pid = ::fork();
    if (pid < 0) {
        std::fprintf(stderr, "measured_exec: fork: %s\n", std::strerror(errno));
        return 127;
    }
    if (pid == 0) {
        ::prctl(PR_SET_PDEATHSIG, SIGKILL, 0, 0, 0);
        if (::getppid() != parent) ::_exit(127);
        ::execvp(argv[2], argv + 2);
        std::fprintf(stderr, "measured_exec: cannot run %s: %s\n", argv[2], std::strerror(errno));
        ::_exit(127);
    }
    int status = 0;
    struct rusage ru {};
    pid_t w = -1;
    do {
        w = ::wait4(pid, &status, 0, &ru);
    } while (w < 0 && errno == EINTR);
    if (w != pid) {
        std::fprintf(stderr, "measured_exec: wait4: %s\n", std::strerror(errno));
        return 127;
    }
    if (FILE* f = std::fopen(argv[1], "w")) {
        std::fprintf(f, "max_rss_kib %ld\nuser_s %.6f\nsystem_s %.6f\n", ru.ru_maxrss,
                     double(ru.ru_utime.tv_sec) + 1e-6 * double(ru.ru_utime.tv_usec),
                     double(ru.ru_stime.tv_sec) + 1e-6 * double(ru.ru_stime.tv_usec));
        std::fclose(f);
    } else {
        std::fprintf(stderr, "measured_exec: cannot write %s: %s\n", argv[1], std::strerror(errno));
        return 127;
    }
    if (WIFEXITED(status)) return WEXITSTATUS(status);
    if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
    return 127;
}
