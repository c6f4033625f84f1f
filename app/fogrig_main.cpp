// fogrig: the command-line tool. Commands register themselves in app/commands/.
#include "app/commands/registry.hpp"

int main(int argc, char** argv) {
  return fogrig::app::run_cli("fogrig", "fogrig — FOG/IMU test rig: procedures, acquisition, calibration",
                              argc, argv);
}
