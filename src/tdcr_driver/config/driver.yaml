# Parameters of the rig's driver node (tdcr_driver driver_node); units in the names or below.
# Applies to the node whatever its name or namespace.
/**:
  ros__parameters:
    port: /dev/ttyACM0              # serial_for_url URL: device, pty path, socket://host:port
    baudrate: 115200
    autostart: true                 # configure + activate by itself
    sensor_rate_hz: 100.0           # ADC frames, tendon_tensions and commands to the board
    watchdog_ms: 200                # firmware: release without a valid command (ms)
    command_timeout_s: 0.15         # older motor command -> RELEASE
    stale_reading_s: 0.1            # older force reading -> RELEASE
    tension_limit_n: 45.0           # per tendon, below the motors' 50 N
    motor_polarity: [1, 1]          # sign that makes a positive duty pull the tendon
    hello_timeout_s: 5.0            # the Uno resets on open: wait for its HELLO
    silence_timeout_s: 0.5          # no valid frame this long -> reopen the port
    reconnect:
      initial_delay_s: 0.1
      max_delay_s: 1.0
    amplifier: adc                  # adc (PMX analog outputs -> Arduino ADC) or pmx (TCP)
    adc:
      offset_counts: [102.0, 102.0]           # ADC counts at 0 N (tare sets them)
      gain_n_per_count: [0.05555555555555555, 0.05555555555555555]   # N per count (1/18)
    pmx:
      url: socket://192.168.1.100:55000
      value_query: "MSV?"           # check the PMX command list for your channel set-up
      setup_commands: [""]          # sent after connecting, each must answer 0
      timeout_s: 0.2
      offset: [0.0, 0.0]
      gain_n_per_unit: [1.0, 1.0]
    tare_samples: 50
    diagnostics_period_s: 0.1
