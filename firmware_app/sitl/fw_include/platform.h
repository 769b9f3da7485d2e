/* Host stand-in: the platform queries the app uses (platform/interface/platform.h:37-55,83,85). */
#ifndef FAKE_PLATFORM_H
#define FAKE_PLATFORM_H

#include "autoconf.h"

typedef enum {
#ifdef CONFIG_SENSORS_BMI088_BMP3XX
  SensorImplementation_bmi088_bmp3xx,
#endif
#ifdef CONFIG_SENSORS_BMI088_SPI
  SensorImplementation_bmi088_spi_bmp3xx,
#endif
#ifdef CONFIG_SENSORS_MPU9250_LPS25H
  SensorImplementation_mpu9250_lps25h,
#endif
#ifdef CONFIG_SENSORS_BOSCH
  SensorImplementation_bosch,
#endif
  SensorImplementation_COUNT,
} SensorImplementation_t;

/** "CF20", "CF21" (platform_cf2.c:39,48), "C21B" (platform_cf21bl.c:39), ... */
const char *platformConfigGetDeviceType(void);
SensorImplementation_t platformConfigGetSensorImplementation(void);

#endif
