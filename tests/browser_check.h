// Loading a report page in a real browser (Debian's headless Chromium) from a test: what the
// console said, the DOM after the page's own load check ran, and a screenshot.
#ifndef TESTS_BROWSER_CHECK_H_
#define TESTS_BROWSER_CHECK_H_

#include <filesystem>
#include <string>
#include <vector>

#include "tests/cli_helpers.h"

namespace nerf {

struct BrowserResult {
  bool ran = false;                  // chromium started and exited 0
  std::string dom;                   // the document after load
  std::vector<std::string> console;  // console messages (errors and others)
  std::filesystem::path screenshot;  // PNG
  std::string log;                   // everything chromium printed, for failure messages
};

inline std::string ChromiumBinary() {
  for (const char* candidate : {"/usr/bin/chromium", "/usr/bin/chromium-browser"}) {
    if (std::filesystem::exists(candidate)) return candidate;
  }
  return "";
}

// Flags for a root user on a machine with no network (each background service would try to reach
// Google's hosts), in a fresh profile.
inline std::string ChromiumCommand(const std::filesystem::path& profile) {
  return ChromiumBinary() +
         " --headless=new --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking"
         " --disable-component-update --disable-sync --disable-dev-shm-usage --autoplay-policy=no-user-gesture-required"
         " --enable-unsafe-swiftshader"
         " --user-data-dir=" + profile.string() + " --virtual-time-budget=15000";
}

inline BrowserResult LoadInBrowser(const std::filesystem::path& page, const std::filesystem::path& work) {
  namespace fs = std::filesystem;
  BrowserResult result;
  fs::create_directories(work);
  const std::string url = "file://" + fs::absolute(page).string();
  // The DOM after the load event, with console messages in the log.
  const CommandResult dump = RunCommand(ChromiumCommand(work / "profile_dom") +
                                        " --enable-logging=stderr --v=0 --dump-dom " + url);
  result.log = dump.output;
  const size_t html = dump.output.find("<html");
  result.dom = html == std::string::npos ? "" : dump.output.substr(html);
  size_t at = 0;
  while ((at = dump.output.find("CONSOLE(", at)) != std::string::npos) {
    const size_t end = dump.output.find('\n', at);
    result.console.push_back(dump.output.substr(at, end - at));
    at = end;
  }
  result.screenshot = work / "screenshot.png";
  fs::remove(result.screenshot);
  const CommandResult shot = RunCommand(ChromiumCommand(work / "profile_shot") + " --window-size=1280,2400 --screenshot=" +
                                        result.screenshot.string() + " " + url);
  result.log += shot.output;
  result.ran = dump.exit_code == 0 && shot.exit_code == 0 && fs::exists(result.screenshot);
  return result;
}

}  // namespace nerf

#endif  // TESTS_BROWSER_CHECK_H_
