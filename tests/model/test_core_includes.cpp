/* core_includes: the dependency rule of the control core (docs/architecture.md).
 * Every #include of firmware/src/core/{*.c} and firmware/include/wmr/{*.h} must be
 * one of the C standard headers below or a project header "wmr/...". */
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#ifndef WMR_SOURCE_DIR
#error "WMR_SOURCE_DIR must be defined by the build"
#endif

namespace fs = std::filesystem;

namespace {

const std::set<std::string> kAllowed = {"math.h",    "string.h", "stdint.h", "stddef.h",
                                        "stdbool.h", "float.h",  "limits.h", "errno.h",
                                        "stdio.h"};

std::vector<fs::path> files_in(const fs::path &dir, const std::string &ext)
{
    std::vector<fs::path> out;
    for (const auto &e : fs::directory_iterator(dir)) {
        if (e.is_regular_file() && e.path().extension() == ext) out.push_back(e.path());
    }
    return out;
}

/* The offending include lines of one file ("path:line: text"). */
std::vector<std::string> bad_includes(const fs::path &file)
{
    std::vector<std::string> bad;
    std::ifstream in(file);
    std::string line;
    int n = 0;
    bool in_comment = false;
    while (std::getline(in, line)) {
        ++n;
        /* skip block comments (an include inside one is not compiled) */
        std::string code;
        for (size_t i = 0; i < line.size(); ++i) {
            if (in_comment) {
                if (line.compare(i, 2, "*/") == 0) { in_comment = false; ++i; }
            } else if (line.compare(i, 2, "/*") == 0) {
                in_comment = true;
                ++i;
            } else if (line.compare(i, 2, "//") == 0) {
                break;
            } else {
                code += line[i];
            }
        }
        /* a preprocessor include: optional blanks, '#', blanks, "include" */
        size_t i = code.find_first_not_of(" \t");
        if (i == std::string::npos || code[i] != '#') continue;
        i = code.find_first_not_of(" \t", i + 1u);
        if (i == std::string::npos || code.compare(i, 7, "include") != 0) continue;
        i = code.find_first_not_of(" \t", i + 7u);
        const char open = (i == std::string::npos) ? '\0' : code[i];
        const char close = (open == '<') ? '>' : (open == '"') ? '"' : '\0';
        const size_t end = (close != '\0') ? code.find(close, i + 1u) : std::string::npos;
        if (end == std::string::npos) {
            bad.push_back(file.string() + ":" + std::to_string(n) + ": (macro include) " + line);
            continue;
        }
        const std::string name = code.substr(i + 1u, end - i - 1u);
        const bool ok = (open == '<' && kAllowed.count(name) != 0u) ||
                        (open == '"' && name.rfind("wmr/", 0) == 0 && name.find("..") == std::string::npos);
        if (!ok) bad.push_back(file.string() + ":" + std::to_string(n) + ": " + line);
    }
    return bad;
}

} // namespace

TEST(CoreIncludes, OnlyStandardAndProjectHeaders)
{
    const fs::path root = WMR_SOURCE_DIR;
    std::vector<fs::path> files = files_in(root / "firmware/src/core", ".c");
    const std::vector<fs::path> headers = files_in(root / "firmware/include/wmr", ".h");
    files.insert(files.end(), headers.begin(), headers.end());
    ASSERT_GE(files.size(), 4u) << "no sources found under " << root;
    std::vector<std::string> bad;
    for (const fs::path &f : files) {
        const std::vector<std::string> b = bad_includes(f);
        bad.insert(bad.end(), b.begin(), b.end());
    }
    std::string report;
    for (const std::string &b : bad) report += "  " + b + "\n";
    std::printf("%zu files scanned\n", files.size());
    EXPECT_TRUE(bad.empty()) << "includes outside the core's allowed list:\n" << report;
}

TEST(CoreIncludes, TheScannerCatchesAForbiddenInclude)
{
    const fs::path tmp = fs::temp_directory_path() / "wmr_core_includes_probe.c";
    {
        std::ofstream o(tmp);
        o << "/* #include <pthread.h> in a comment is fine */\n#include <math.h>\n"
             "#include \"wmr/plan.h\"\n  #  include <unistd.h>\n#include \"../sim/x.h\"\n";
    }
    const std::vector<std::string> b = bad_includes(tmp);
    fs::remove(tmp);
    ASSERT_EQ(b.size(), 2u);
    EXPECT_NE(b[0].find("unistd.h"), std::string::npos);
    EXPECT_NE(b[1].find("sim/x.h"), std::string::npos);
}
