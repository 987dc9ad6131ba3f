#include "commands.h"

#include "core/types.h"

#include <iostream>

namespace tegel {

int runGuarded(const char* command, const std::function<int()>& body) {
  try {
    return body();
  } catch (const InputError& e) {
    std::cerr << "tegel " << command << ": error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "tegel " << command << ": internal error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace tegel
