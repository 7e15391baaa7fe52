// tdcr_rig: firmware of the tendon rig's Arduino Uno + Adafruit Motor Shield v2.
//
// Speaks protocol version 1 of tdcr_driver (doc/protocol.md; Python reference:
// tdcr_driver/protocol.py) at 115200 baud: HELLO after reset and on request, signed motor
// commands -4095..4095 (12-bit PCA9685 PWM; the sign is the direction, 0 = RELEASE), ADC
// frames of A0/A1 every sample period, STATUS every 100 ms and on a change of its flags.
// Watchdog: without a valid MOTOR_COMMAND or RELEASE for watchdog_ms (default 200 ms) both
// motors are released (coasting) and WATCHDOG_TRIPPED is set.
//
// The shield's PCA9685 (I2C 0x60) is driven over Wire here, as the Adafruit library does
// (that library is not needed): motor M1 = PWM channel 8, IN2 9, IN1 10; M2 = PWM 13,
// IN2 12, IN1 11. FORWARD = IN1 high, IN2 low; BACKWARD = IN1 low, IN2 high; RELEASE = both
// low (the TB6612 outputs float: the motor coasts).

#include <Arduino.h>
#include <Wire.h>
#include <util/crc16.h>

// ------------------------------------------------------------------ configuration
#define FW_MAJOR 0
#define FW_MINOR 1
#define FW_PATCH 0
#define PROTOCOL_VERSION 1
#define DEFAULT_WATCHDOG_MS 200
#define DEFAULT_SAMPLE_PERIOD_MS 10
#define STATUS_PERIOD_MS 100
#define ADC_PIN_1 A0
#define ADC_PIN_2 A1

// ------------------------------------------------------------------ protocol constants
#define SYNC_0 0xA5
#define SYNC_1 0x5A
#define HEADER_SIZE 6
#define MAX_PAYLOAD 32
#define MAX_FRAME (HEADER_SIZE + MAX_PAYLOAD + 2)
#define DUTY_MAX 4095

#define T_HELLO_REQUEST 0x01
#define T_MOTOR_COMMAND 0x02
#define T_RELEASE 0x03
#define T_CONFIGURE 0x04
#define T_HELLO 0x81
#define T_STATUS 0x82
#define T_ADC 0x83

#define F_WATCHDOG_TRIPPED 0x01
#define F_DRIVER_FAULT 0x02
#define F_MOTORS_RELEASED 0x04
#define F_RX_OVERFLOW 0x08
#define F_NOT_CONFIGURED 0x10

// ------------------------------------------------------------------ PCA9685
#define PCA_ADDR 0x60
#define PCA_MODE1 0x00
#define PCA_PRESCALE 0xFE
#define PCA_LED0_ON_L 0x06
#define PCA_PRESCALE_1600HZ 0x03  // the Motor Shield library's value for AFMS.begin(1600)

struct MotorPins { uint8_t pwm, in1, in2; };
static const MotorPins MOTORS[2] = {{8, 10, 9}, {13, 11, 12}};

static uint16_t g_flags = F_WATCHDOG_TRIPPED | F_MOTORS_RELEASED | F_NOT_CONFIGURED;
static uint16_t g_crc_errors = 0;
static uint16_t g_watchdog_trips = 0;
static int16_t g_duty[2] = {0, 0};
static uint8_t g_last_command_seq = 0;
static uint8_t g_tx_seq = 0;
static uint16_t g_watchdog_ms = DEFAULT_WATCHDOG_MS;
static uint16_t g_sample_period_ms = DEFAULT_SAMPLE_PERIOD_MS;
static uint32_t g_last_command_ms = 0;
static uint32_t g_next_adc_ms = 0;
static uint32_t g_next_status_ms = 0;

static bool pca_write(uint8_t reg, const uint8_t *data, uint8_t n) {
  Wire.beginTransmission(PCA_ADDR);
  Wire.write(reg);
  Wire.write(data, n);
  return Wire.endTransmission() == 0;
}

static bool pca_write8(uint8_t reg, uint8_t value) { return pca_write(reg, &value, 1); }

static bool pca_set_pwm(uint8_t channel, uint16_t on, uint16_t off) {
  uint8_t d[4] = {(uint8_t)on, (uint8_t)(on >> 8), (uint8_t)off, (uint8_t)(off >> 8)};
  return pca_write(PCA_LED0_ON_L + 4 * channel, d, 4);
}

static bool pca_set_pin(uint8_t channel, bool high) {
  return high ? pca_set_pwm(channel, 4096, 0) : pca_set_pwm(channel, 0, 0);
}

static bool pca_begin() {
  bool ok = pca_write8(PCA_MODE1, 0x00);       // reset mode
  ok = pca_write8(PCA_MODE1, 0x10) && ok;      // sleep, to set the prescaler
  ok = pca_write8(PCA_PRESCALE, PCA_PRESCALE_1600HZ) && ok;
  ok = pca_write8(PCA_MODE1, 0x00) && ok;      // wake
  delay(5);
  ok = pca_write8(PCA_MODE1, 0xA0) && ok;      // restart + register auto-increment
  return ok;
}

// Apply a signed duty: sign = direction, 0 = RELEASE (coast).
static bool motor_apply(uint8_t m, int16_t duty) {
  const MotorPins &p = MOTORS[m];
  bool ok;
  if (duty == 0) {
    ok = pca_set_pin(p.in1, false) && pca_set_pin(p.in2, false);
    ok = pca_set_pwm(p.pwm, 0, 0) && ok;
  } else {
    uint16_t speed = duty > 0 ? duty : -duty;
    ok = pca_set_pin(p.in1, duty > 0) && pca_set_pin(p.in2, duty < 0);
    ok = (speed >= DUTY_MAX ? pca_set_pwm(p.pwm, 4096, 0) : pca_set_pwm(p.pwm, 0, speed)) && ok;
  }
  return ok;
}

static void set_duties(int16_t d1, int16_t d2) {
  bool ok = motor_apply(0, d1);
  ok = motor_apply(1, d2) && ok;
  g_duty[0] = d1;
  g_duty[1] = d2;
  if (ok) g_flags &= ~F_DRIVER_FAULT; else g_flags |= F_DRIVER_FAULT;
  if (d1 == 0 && d2 == 0) g_flags |= F_MOTORS_RELEASED; else g_flags &= ~F_MOTORS_RELEASED;
}

// ------------------------------------------------------------------ frames out
static void send_frame(uint8_t type, const uint8_t *payload, uint8_t n) {
  uint8_t head[6] = {SYNC_0, SYNC_1, PROTOCOL_VERSION, type, g_tx_seq++, n};
  uint16_t crc = 0xFFFF;
  for (uint8_t i = 2; i < 6; i++) crc = _crc_xmodem_update(crc, head[i]);
  for (uint8_t i = 0; i < n; i++) crc = _crc_xmodem_update(crc, payload[i]);
  Serial.write(head, 6);
  if (n) Serial.write(payload, n);
  Serial.write((uint8_t)crc);
  Serial.write((uint8_t)(crc >> 8));
}

static void put16(uint8_t *p, uint16_t v) { p[0] = v; p[1] = v >> 8; }

static void send_hello() {
  uint8_t p[8] = {PROTOCOL_VERSION, FW_MAJOR, FW_MINOR, FW_PATCH};
  put16(p + 4, g_watchdog_ms);
  put16(p + 6, g_sample_period_ms);
  send_frame(T_HELLO, p, sizeof p);
}

static void send_status() {
  uint8_t p[11];
  put16(p, g_flags);
  put16(p + 2, g_crc_errors);
  put16(p + 4, g_watchdog_trips);
  put16(p + 6, (uint16_t)g_duty[0]);
  put16(p + 8, (uint16_t)g_duty[1]);
  p[10] = g_last_command_seq;
  send_frame(T_STATUS, p, sizeof p);
  g_flags &= ~F_RX_OVERFLOW;
}

static void send_adc() {
  uint8_t p[8];
  uint32_t t = micros();
  put16(p, (uint16_t)t);
  put16(p + 2, (uint16_t)(t >> 16));
  put16(p + 4, analogRead(ADC_PIN_1));
  put16(p + 6, analogRead(ADC_PIN_2));
  send_frame(T_ADC, p, sizeof p);
}

// ------------------------------------------------------------------ frames in
static uint8_t rx[MAX_FRAME];
static uint8_t rx_len = 0;

static int16_t get16(const uint8_t *p) { return (int16_t)(p[0] | (p[1] << 8)); }

static void handle_frame(uint8_t type, uint8_t seq, const uint8_t *p, uint8_t n) {
  uint16_t old_flags = g_flags;
  if (type == T_HELLO_REQUEST && n == 0) {
    send_hello();
  } else if (type == T_MOTOR_COMMAND && n == 4) {
    int16_t d1 = get16(p), d2 = get16(p + 2);
    if (d1 < -DUTY_MAX || d1 > DUTY_MAX || d2 < -DUTY_MAX || d2 > DUTY_MAX) return;
    g_last_command_ms = millis();
    g_last_command_seq = seq;
    g_flags &= ~F_WATCHDOG_TRIPPED;
    if (d1 != g_duty[0] || d2 != g_duty[1]) set_duties(d1, d2);
  } else if (type == T_RELEASE && n == 0) {
    g_last_command_ms = millis();
    g_last_command_seq = seq;
    g_flags &= ~F_WATCHDOG_TRIPPED;
    if (g_duty[0] || g_duty[1]) set_duties(0, 0);
  } else if (type == T_CONFIGURE && n == 4) {
    uint16_t sp = get16(p), wd = get16(p + 2);
    if (sp < 1 || sp > 1000 || wd < 10 || wd > 10000) return;
    g_sample_period_ms = sp;
    g_watchdog_ms = wd;
    g_flags &= ~F_NOT_CONFIGURED;
    send_status();
    return;
  }
  if (g_flags != old_flags) send_status();
}

static void drop(uint8_t k) {
  memmove(rx, rx + k, rx_len - k);
  rx_len -= k;
}

// Resynchronising parser, the same rules as protocol.Decoder: on a bad header or CRC drop one
// byte and search the next sync pair.
static void parse() {
  for (;;) {
    uint8_t i = 0;
    while (i < rx_len && !(rx[i] == SYNC_0 && (i + 1 >= rx_len || rx[i + 1] == SYNC_1))) i++;
    if (i) drop(i);
    if (rx_len < HEADER_SIZE) return;
    uint8_t n = rx[5];
    if (n > MAX_PAYLOAD) { g_crc_errors += g_crc_errors != 0xFFFF; drop(1); continue; }
    uint8_t end = HEADER_SIZE + n + 2;
    if (rx_len < end) return;
    uint16_t crc = 0xFFFF;
    for (uint8_t k = 2; k < HEADER_SIZE + n; k++) crc = _crc_xmodem_update(crc, rx[k]);
    uint16_t got = rx[HEADER_SIZE + n] | (rx[HEADER_SIZE + n + 1] << 8);
    if (crc != got) { g_crc_errors += g_crc_errors != 0xFFFF; drop(1); continue; }
    if (rx[2] == PROTOCOL_VERSION) handle_frame(rx[3], rx[4], rx + HEADER_SIZE, n);
    drop(end);
  }
}

static void receive() {
  int avail = Serial.available();
  if (avail >= SERIAL_RX_BUFFER_SIZE - 1) g_flags |= F_RX_OVERFLOW;
  while (Serial.available()) {
    if (rx_len == MAX_FRAME) drop(1);
    rx[rx_len++] = Serial.read();
    parse();
  }
}

// ------------------------------------------------------------------ main
void setup() {
  Serial.begin(115200);
  Wire.begin();
  Wire.setClock(400000);
  if (!pca_begin()) g_flags |= F_DRIVER_FAULT;
  set_duties(0, 0);
  uint32_t now = millis();
  g_last_command_ms = now;
  g_next_adc_ms = now;
  g_next_status_ms = now + STATUS_PERIOD_MS;
  send_hello();
}

void loop() {
  receive();
  uint32_t now = millis();
  if (!(g_flags & F_WATCHDOG_TRIPPED) && (uint32_t)(now - g_last_command_ms) > g_watchdog_ms) {
    g_flags |= F_WATCHDOG_TRIPPED;
    if (g_watchdog_trips != 0xFFFF) g_watchdog_trips++;
    set_duties(0, 0);
    send_status();
  }
  if ((int32_t)(now - g_next_adc_ms) >= 0) {
    send_adc();
    g_next_adc_ms += g_sample_period_ms;
    if ((int32_t)(now - g_next_adc_ms) > (int32_t)g_sample_period_ms) g_next_adc_ms = now;
  }
  if ((int32_t)(now - g_next_status_ms) >= 0) {
    send_status();
    g_next_status_ms = now + STATUS_PERIOD_MS;
  }
}
