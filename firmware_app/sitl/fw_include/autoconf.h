/* Host stand-in for the firmware build's generated Kconfig header: the cf2
 * platform's sensor drivers, both compiled into one image (configs/defconfig). */
#ifndef FAKE_AUTOCONF_H
#define FAKE_AUTOCONF_H

#define CONFIG_SENSORS_BMI088_BMP3XX 1
#define CONFIG_SENSORS_MPU9250_LPS25H 1
/* the app's app-config */
#define CONFIG_CONTROLLER_OOT 1

#endif
