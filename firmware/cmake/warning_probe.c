/* Compiled only by the ctest firmware.warning_fails_build: one unused variable, which -Wall
 * reports and -Werror must turn into a failed build. Not part of the firmware. */
int duav_fw_warning_probe(void);
int duav_fw_warning_probe(void) {
  int unused = 0;
  return 1;
}
