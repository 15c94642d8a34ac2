// Replays a fuzz target's corpus with the normal compiler (no libFuzzer): every
// file of every directory given is passed once to LLVMFuzzerTestOneInput. The
// CTest tests fuzz_corpus_<target> run this over tests/fuzz/corpus/<target>,
// which holds the seeds and every crash the fuzzer ever found (the regression
// tests). Fails if a directory is missing or empty; a broken property aborts.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size);

int main(int argc, char **argv)
{
    if (argc < 2) {
        std::fprintf(stderr, "usage: %s CORPUS_DIR|FILE...\n", argv[0]);
        return 2;
    }
    std::size_t total = 0;
    for (int a = 1; a < argc; ++a) {
        const std::filesystem::path arg(argv[a]);
        std::vector<std::filesystem::path> files;
        std::error_code ec;
        if (std::filesystem::is_directory(arg, ec)) {
            for (const auto &e : std::filesystem::directory_iterator(arg)) {
                if (e.is_regular_file()) {
                    files.push_back(e.path());
                }
            }
        } else if (std::filesystem::is_regular_file(arg, ec)) {
            files.push_back(arg);
        }
        if (files.empty()) {
            std::fprintf(stderr, "%s: no corpus files (missing or empty)\n", argv[a]);
            return 1;
        }
        std::sort(files.begin(), files.end());
        for (const auto &f : files) {
            std::ifstream in(f, std::ios::binary);
            const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
            if (!in.good() && !in.eof()) {
                std::fprintf(stderr, "%s: cannot read\n", f.c_str());
                return 1;
            }
            // A copy of exactly the file's size: ASan sees any read past its end.
            std::vector<std::uint8_t> data(bytes.begin(), bytes.end());
            std::uint8_t *p = data.empty() ? nullptr : data.data();
            (void)LLVMFuzzerTestOneInput(p, data.size());
            ++total;
        }
        std::printf("%s: %zu inputs replayed\n", argv[a], files.size());
    }
    std::printf("replayed %zu inputs: every property held\n", total);
    return 0;
}
