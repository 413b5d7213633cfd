// core/temp_names: the one reader of shadeval's temporary names (image_io's sweep and the
// cache's sweep both use it), on what its writers make and on names that only look alike.
#include <string>

#include <gtest/gtest.h>

#include "core/temp_names.h"

namespace shadeval {
namespace {

using Kind = TempName::Kind;

TEST(TempNames, FileNamesRoundTrip) {
    for (const auto& [stem, ext] : {std::pair<std::string, std::string>{"image", ".exr"},
                                    {"image.aux", ".exr"},  // dots in the stem
                                    {"report", ""},         // no extension
                                    {"x.tar", ".gz"},
                                    {"a.tmp9-9", ".png"},  // the stem holds a temporary's form
                                    {"", ".json"},
                                    {"weird", "."}}) {
        const std::string name = temp_file_name(stem, 123456789, 42, ext);
        const TempName t = parse_temp_name(name);
        EXPECT_EQ(t.kind, Kind::File) << name;
        EXPECT_EQ(t.pid, 123456789) << name;
        EXPECT_EQ(t.n, 42u) << name;
        EXPECT_EQ(t.stem, stem) << name;
        EXPECT_EQ(t.ext, ext) << name;
    }
    EXPECT_EQ(temp_file_name("image.aux", 7, 3, ".exr"), ".image.aux.tmp7-3.exr");
}

TEST(TempNames, StagedFoldersRoundTrip) {
    const std::string name = staged_folder_name("stage", "node7.lan", 99, 0, "reference-abc");
    EXPECT_EQ(name, ".stage-node7.lan-99-0-reference-abc");
    TempName t = parse_temp_name(name);
    EXPECT_EQ(t.kind, Kind::Stage);
    EXPECT_EQ(t.pid, 99);
    EXPECT_EQ(t.host, "node7.lan");
    EXPECT_EQ(t.entry, "reference-abc");                        // the entry may hold '-'
    t = parse_temp_name(".trash-h-5-2-povray-abc.tmp1-2.exr");  // a folder name wins
    EXPECT_EQ(t.kind, Kind::Trash);
    EXPECT_EQ(t.pid, 5);
    EXPECT_EQ(parse_temp_name(".stage-h-5-2-").kind, Kind::Stage);  // empty entry
}

TEST(TempNames, AmbiguousNameReadsWithItsExtension) {
    // The temporary of "x.tmp3-4" (stem "x", extension ".tmp3-4") by writer 1.
    const TempName t = parse_temp_name(".x.tmp1-2.tmp3-4");
    EXPECT_EQ(t.kind, Kind::File);
    EXPECT_EQ(t.pid, 1);
    EXPECT_EQ(t.stem, "x");
    EXPECT_EQ(t.ext, ".tmp3-4");
}

TEST(TempNames, LookAlikesAreNotTemporaries) {
    for (const char* name : {
             "image.tmp1-2.exr",        // no leading dot: a user's file
             ".tmp1-2.exr",             // no stem dot before .tmp
             ".a.tmp1234567890-2.exr",  // pid of 10 digits
             ".a.tmp-2.exr",            // no pid
             ".a.tmp12-.exr",           // no counter
             ".a.tmp12.exr",            // no dash
             ".a.tmp1-2-3.exr",         // a second dash
             ".a.tmp1a-2.exr",          // not digits
             ".a.tmp1-2.tar.gz",        // an extension with a dot: not what temp_name makes
             ".a.TMP1-2.exr",           // case matters
             ".shadeval-lock",          // the lock file
             ".stage-h-1-x",            // no counter
             ".stage--1-2-x",           // empty host
             ".stage-h-x-2-e",          // pid not digits
             "stage-h-1-2-x",           // no leading dot
             ".staged-h-1-2-x",         // another kind
             "meta.json",
             "",
             ".",
             "..",
         }) {
        const TempName t = parse_temp_name(name);
        EXPECT_EQ(t.kind, Kind::None) << name;
        EXPECT_EQ(t.pid, 0) << name;
    }
}

}  // namespace
}  // namespace shadeval
