// Nothing outlives shadeval: the external renderers it runs, their descendants (also those
// that call setsid) and its temporary files and folders. One registry per process, used by
// the process runner (core/process.cpp), the temporary folders of the runners and the
// temporary names of atomic writes (core/image_io.cpp).
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <mutex>
#include <string>

namespace shadeval::cleanup {

// Called first in main(), before any other thread exists:
// - SIGINT, SIGTERM and SIGHUP are blocked in every thread and taken by one thread of their
//   own, which kills the running renderers (their process groups and every descendant),
//   removes the registered temporary paths (after any commit in progress has finished) and
//   exits with 128 + the signal's number. A signal that was ignored when shadeval started
//   (nohup, `&` in a script) stays ignored.
// - SIGXFSZ is ignored, so a write past the file size limit fails with EFBIG and is
//   reported (and its temporary file removed) instead of killing the process.
// - shadeval becomes a child subreaper (PR_SET_CHILD_SUBREAPER): an orphaned descendant of a
//   renderer, also one that left its process group with setsid, is reparented to shadeval,
//   where kill_orphans() finds it.
void install();

// Makes this process a child subreaper (idempotent; install() does it too).
void become_subreaper();

// Running renderer processes, each the leader of its own process group. register_child is
// called with the lock of child_lock() held across the fork, so that no scan of orphans
// ever sees a child that is not registered yet.
std::unique_lock<std::mutex> child_lock();
void register_child_locked(pid_t pid);
void unregister_child(pid_t pid);

// Kills (SIGKILL) and reaps this process's descendants that belong to no running renderer:
// what a finished or killed renderer left behind, in its process group or reparented to us
// after setsid. Processes this process started by other means (they share its process
// group) are left alone. Waits at most `max_seconds` for them to go.
void kill_orphans(double max_seconds = 2.0);

// Whether no process `pid` exists any more (kill(pid, 0) fails with ESRCH): the files a
// writer of that pid left can be removed. False for pid <= 0 (not a writer's), for this
// process, and when the answer is unknown (EPERM: a live process of another user).
bool pid_is_gone(long pid);

// Temporary files and folders, removed by the signal thread if shadeval is interrupted.
void add_temp(const std::filesystem::path& path);
void remove_temp(const std::filesystem::path& path);

// Held while a set of files is moved into place (image_io's commits): an interrupting
// signal waits for it, so a commit is never cut between two renames by SIGINT or SIGTERM.
std::unique_lock<std::mutex> commit_lock();

// The folder for temporary files: $TMPDIR, or /tmp when it is unset or empty. "" with
// `error` ("cannot create a temporary folder: TMPDIR=/x: No such file or directory") when it
// is missing, not a folder or not writable: commands check it before their first render.
std::filesystem::path temp_root(std::string& error);

// A fresh folder `TMPDIR/<prefix>-<pid>-XXXXXX` (e.g. prefix "shadeval-povray"), registered
// with add_temp. Folders `<prefix>-<pid>-*` of processes that are no longer alive (a run
// killed with SIGKILL) are removed first. Returns the folder, or "" with `error` set to a
// message naming the folder and the reason.
std::filesystem::path make_temp_dir(const std::string& prefix, std::string& error);

}  // namespace shadeval::cleanup
