// Test helper: read an LCM event log (lcm-logger's or the logger's file://)
// with LCM's C eventlog reader and decode the wmr channels with the generated
// C types.
#ifndef WMR_TESTS_LCM_LOG_READER_H
#define WMR_TESTS_LCM_LOG_READER_H

#include <lcm/eventlog.h>

#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "wmr_drives_t.h"
#include "wmr_loop_state_t.h"
#include "wmr_reference_t.h"
#include "wmr_scaler_t.h"
#include "wmr_stats_t.h"
#include "wmr_torques_t.h"

struct DecodedLog {
    std::map<std::string, int> count; // messages per channel
    int undecodable = 0;
    std::vector<wmr_loop_state_t> state; // strings are not kept (pointers cleared)
    std::vector<wmr_reference_t> reference;
    std::vector<wmr_torques_t> torques;
    std::vector<wmr_scaler_t> scaler;
    std::vector<wmr_drives_t> drives;
    std::vector<wmr_stats_t> stats;
    std::vector<std::string> state_run_names, scaler_mode_names, drive_state_names;
    bool opened = false;
};

template <typename T, typename Dec, typename Cln>
static bool decode_into(const lcm_eventlog_event_t *ev, std::vector<T> &v, Dec dec, Cln cln)
{
    T m;
    if (dec(ev->data, 0, ev->datalen, &m) != ev->datalen) {
        return false;
    }
    v.push_back(m);
    cln(&m);
    return true;
}

inline DecodedLog read_wmr_log(const std::string &path)
{
    DecodedLog out;
    lcm_eventlog_t *log = lcm_eventlog_create(path.c_str(), "r");
    if (log == nullptr) {
        return out;
    }
    out.opened = true;
    for (lcm_eventlog_event_t *ev = lcm_eventlog_read_next_event(log); ev != nullptr;
         ev = lcm_eventlog_read_next_event(log)) {
        const std::string ch(ev->channel, static_cast<size_t>(ev->channellen));
        out.count[ch] += 1;
        bool ok = true;
        if (ch == "WMR_STATE") {
            wmr_loop_state_t m;
            ok = wmr_loop_state_t_decode(ev->data, 0, ev->datalen, &m) == ev->datalen;
            if (ok) {
                out.state_run_names.emplace_back(m.run_state_name);
                wmr_loop_state_t c = m;
                c.run_state_name = nullptr;
                c.fault_name = nullptr;
                out.state.push_back(c);
                wmr_loop_state_t_decode_cleanup(&m);
            }
        } else if (ch == "WMR_REFERENCE") {
            ok = decode_into(ev, out.reference, wmr_reference_t_decode, wmr_reference_t_decode_cleanup);
        } else if (ch == "WMR_TORQUES") {
            ok = decode_into(ev, out.torques, wmr_torques_t_decode, wmr_torques_t_decode_cleanup);
        } else if (ch == "WMR_SCALER") {
            wmr_scaler_t m;
            ok = wmr_scaler_t_decode(ev->data, 0, ev->datalen, &m) == ev->datalen;
            if (ok) {
                out.scaler_mode_names.emplace_back(m.mode_name);
                wmr_scaler_t c = m;
                c.mode_name = nullptr;
                out.scaler.push_back(c);
                wmr_scaler_t_decode_cleanup(&m);
            }
        } else if (ch == "WMR_DRIVES") {
            wmr_drives_t m;
            ok = wmr_drives_t_decode(ev->data, 0, ev->datalen, &m) == ev->datalen;
            if (ok) {
                out.drive_state_names.emplace_back(m.cia402_state_name[0]);
                wmr_drives_t c = m;
                c.cia402_state_name[0] = nullptr;
                c.cia402_state_name[1] = nullptr;
                out.drives.push_back(c);
                wmr_drives_t_decode_cleanup(&m);
            }
        } else if (ch == "WMR_STATS") {
            ok = decode_into(ev, out.stats, wmr_stats_t_decode, wmr_stats_t_decode_cleanup);
        } else {
            ok = false;
        }
        if (!ok) {
            out.undecodable += 1;
        }
        lcm_eventlog_free_event(ev);
    }
    lcm_eventlog_destroy(log);
    return out;
}

#endif
