/* The JSON writer of the C++ tools (wmr-plan --json, wmr-sil --json): an
 * object of members, one per line, in the order they are added:
 *
 *     wmr::json::Object j(17);           // numbers with %.17g (round-trip exact)
 *     j.num("eta", 0.91).str("mode", "online").nums("goal", {1.5, 7.0, 90.0});
 *     std::string text = j.text();       // "{\n  \"eta\": 0.91,\n ... }\n"
 *
 * A number that is not finite is written null; strings are escaped as RFC 8259
 * asks (quote, backslash, control characters as \u00XX). Header only. */
#ifndef WMR_JSON_HPP
#define WMR_JSON_HPP

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <initializer_list>
#include <string>

namespace wmr::json {

/* v with the given significant digits (%.Ng), or null. */
inline std::string number(double v, int digits)
{
    if (!std::isfinite(v)) {
        return "null";
    }
    char b[40];
    std::snprintf(b, sizeof b, "%.*g", digits, v);
    return b;
}

/* s as a JSON string, quotes included. */
inline std::string string(const std::string &s)
{
    std::string o = "\"";
    for (const char c : s) {
        if (c == '"' || c == '\\') {
            o += '\\';
            o += c;
        } else if (static_cast<unsigned char>(c) < 0x20u) {
            char b[8];
            std::snprintf(b, sizeof b, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
            o += b;
        } else {
            o += c;
        }
    }
    return o + "\"";
}

class Object {
public:
    explicit Object(int digits) : digits_(digits) {}

    Object &raw(const char *key, const std::string &json_value)
    {
        body_ += (body_.empty() ? "  \"" : ",\n  \"");
        body_ += key;
        body_ += "\": " + json_value;
        return *this;
    }
    Object &num(const char *key, double v) { return raw(key, number(v, digits_)); }
    Object &count(const char *key, uint64_t v) { return raw(key, std::to_string(v)); }
    Object &integer(const char *key, long long v) { return raw(key, std::to_string(v)); }
    Object &boolean(const char *key, bool v) { return raw(key, v ? "true" : "false"); }
    Object &str(const char *key, const std::string &v) { return raw(key, string(v)); }
    Object &null(const char *key) { return raw(key, "null"); }
    Object &nums(const char *key, std::initializer_list<double> v)
    {
        std::string a = "[";
        for (const double x : v) {
            a += (a.size() > 1 ? ", " : "") + number(x, digits_);
        }
        return raw(key, a + "]");
    }

    std::string text() const { return "{\n" + body_ + (body_.empty() ? "}\n" : "\n}\n"); }

private:
    int digits_;
    std::string body_;
};

} // namespace wmr::json

#endif /* WMR_JSON_HPP */
