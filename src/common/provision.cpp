// Serial provisioning console (see provision.h).
#include "provision.h"

#include <Preferences.h>

#include "link.h"  // LINK_KEY_MIN_BYTES, LINK_KEY_MAX_BYTES

namespace provision {

static const char *NS = "wallbot";

static int hex_digit(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

// Parses 32..128 hex digits (16..64 bytes) into key; false (key untouched) on anything else.
static bool parse_key(const String &hex, uint8_t key[LINK_KEY_MAX_BYTES], size_t *len)
{
    size_t n = hex.length();
    if (n < 2 * LINK_KEY_MIN_BYTES || n > 2 * LINK_KEY_MAX_BYTES || n % 2 != 0) return false;
    uint8_t tmp[64];
    for (size_t i = 0; i < n / 2; i++) {
        int hi = hex_digit(hex[2 * i]), lo = hex_digit(hex[2 * i + 1]);
        if (hi < 0 || lo < 0) return false;
        tmp[i] = (uint8_t)(hi << 4 | lo);
    }
    memcpy(key, tmp, n / 2);
    *len = n / 2;
    return true;
}

// FNV-1a of the key: enough to tell two keys apart on a bench, reveals nothing useful.
static uint32_t fingerprint(const uint8_t *key, size_t len)
{
    uint32_t h = 2166136261u;
    for (size_t i = 0; i < len; i++) h = (h ^ key[i]) * 16777619u;
    return h;
}

bool load(Secrets &s)
{
    Preferences p;
    p.begin(NS, true);
    s.key_len = p.getBytesLength("key");
    // A key stored before keys under 16 bytes were refused counts as none: provision a new one.
    if (s.key_len < LINK_KEY_MIN_BYTES || s.key_len > sizeof s.key || p.getBytes("key", s.key, s.key_len) != s.key_len)
        s.key_len = 0;
    s.ssid = p.getString("ssid", "");
    s.pass = p.getString("pass", "");
    p.end();
    return s.key_len > 0;
}

String get(const char *name, const char *dflt)
{
    Preferences p;
    p.begin(NS, true);
    String v = p.getString(name, dflt);
    p.end();
    return v;
}

long get_long(const char *name, long dflt, long lo, long hi)
{
    String v = get(name, "");
    if (v.length() == 0) return dflt;
    char *end = nullptr;
    long x = strtol(v.c_str(), &end, 10);
    return (*end == '\0' && x >= lo && x <= hi) ? x : dflt;
}

bool requested(Stream &io, uint8_t button_pin, uint32_t window_ms)
{
    pinMode(button_pin, INPUT_PULLUP);
    if (digitalRead(button_pin) == LOW) return true;
    io.println("type 'provision' within 3 s for the provisioning console");
    String line;
    uint32_t t0 = millis();
    while (millis() - t0 < window_ms) {
        while (io.available()) {
            char c = (char)io.read();
            if (c == '\n' || c == '\r') {
                if (line == "provision") return true;
                line = "";
            } else if (line.length() < 16) {
                line += c;
            }
        }
        delay(5);
    }
    return false;
}

static String read_line(Stream &io)
{
    String line;
    for (;;) {
        while (!io.available()) delay(5);
        char c = (char)io.read();
        if (c == '\n' || c == '\r') {
            if (line.length()) return line;
        } else if (line.length() < 200) {
            line += c;  // no echo: the key is never shown on the terminal
        }
    }
}

void console(Stream &io, Extra extra, const char *image_name)
{
    io.printf("wallbot %s provisioning console: key, wifi, set, show, erase, done\n", image_name);
    for (;;) {
        io.print("> ");
        String line = read_line(io);
        line.trim();
        int sp = line.indexOf(' ');
        String cmd = sp < 0 ? line : line.substring(0, sp);
        String arg = sp < 0 ? String() : line.substring(sp + 1);
        arg.trim();
        Preferences p;
        if (cmd == "key") {
            uint8_t key[LINK_KEY_MAX_BYTES];
            size_t len = 0;
            if (!parse_key(arg, key, &len)) {
                io.printf("error: key is %u hex digits: it must be %u..%u (%u..%u bytes, an even count; a shorter "
                          "key can be guessed over the link); nothing stored\n", (unsigned)arg.length(),
                          2u * LINK_KEY_MIN_BYTES, 2u * LINK_KEY_MAX_BYTES, LINK_KEY_MIN_BYTES, LINK_KEY_MAX_BYTES);
                continue;
            }
            p.begin(NS, false);
            bool ok = p.putBytes("key", key, len) == len;
            p.end();
            memset(key, 0, sizeof key);
            io.println(ok ? "ok: key stored" : "error: NVS write failed");
        } else if (cmd == "wifi") {
            int sp2 = arg.indexOf(' ');
            if (sp2 <= 0 || sp2 > 32 || arg.length() - sp2 - 1 > 64) {
                io.println("error: usage: wifi <ssid (1..32 chars, no spaces)> <passphrase (0..64 chars)>");
                continue;
            }
            p.begin(NS, false);
            p.putString("ssid", arg.substring(0, sp2));
            p.putString("pass", arg.substring(sp2 + 1));
            p.end();
            io.println("ok: wifi stored");
        } else if (cmd == "set") {
            int sp2 = arg.indexOf(' ');
            String name = sp2 > 0 ? arg.substring(0, sp2) : String();
            if (sp2 <= 0 || sp2 > 15 || name == "key" || name == "ssid" || name == "pass" || name == "adc_lut") {
                io.println("error: usage: set <name (1..15 chars; not key, ssid, pass, adc_lut)> <value>");
                continue;
            }
            p.begin(NS, false);
            p.putString(arg.substring(0, sp2).c_str(), arg.substring(sp2 + 1));
            p.end();
            io.println("ok");
        } else if (cmd == "show") {
            Secrets s;
            load(s);
            io.printf("key: %u bytes, fingerprint %08x\n", (unsigned)s.key_len,
                      s.key_len ? (unsigned)fingerprint(s.key, s.key_len) : 0u);
            io.printf("wifi: ssid '%s', passphrase %u chars\n", s.ssid.c_str(), (unsigned)s.pass.length());
            memset(s.key, 0, sizeof s.key);
        } else if (cmd == "erase") {
            p.begin(NS, false);
            p.clear();
            p.end();
            io.println("ok: erased");
        } else if (cmd == "done") {
            io.println("starting");
            return;
        } else if (!(extra && extra(io, line))) {
            io.println("error: unknown command");
        }
    }
}

}  // namespace provision
