// The configuration files an external renderer reads on its own, outside shadeval's
// command line, as part of the render cache key (validate/cache.h external_cache_key): a
// change to one of them must never let a cached image stand for a fresh render.
//
// POV-Ray 3.7 (vfe/unix/unixoptions.cpp, Process_povray_ini) reads exactly one default INI
// file before its command line, the first that opens of: $POVINI, ./povray.ini in its
// working folder, $HOME/.povray/3.7/povray.ini, /etc/povray/3.7/povray.ini, $HOME/.povrayrc,
// /etc/povray.ini. Options shadeval passes override it, but anything else it sets (Quality,
// Antialias_Gamma, Library_Path, ...) changes the image. It also reads its I/O restrictions
// from $HOME/.povray/3.7/povray.conf and /etc/povray/3.7/povray.conf. shadeval runs POV-Ray
// in a fresh job folder of its own, so ./povray.ini is never one of the user's.
//
// Blender runs with --factory-startup: it reads neither userpref.blend nor startup.blend
// and loads no user scripts; the BLENDER_USER_* and BLENDER_SYSTEM_* variables that move
// its folders are in the executable's identity (validate/cache.cpp).
#pragma once

#include <string>

namespace shadeval {

// "ini PATH:HASH conf PATH:HASH ..." for the files POV-Ray would read now (a missing one
// is named as missing, an unreadable one as unreadable).
std::string povray_config_identity();

}  // namespace shadeval
