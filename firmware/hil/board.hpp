#pragma once
// The Arduino Mega 2560 as simavr models it, running the real firmware ELF: the ATmega2560 core
// at 16 MHz with the peripherals the firmware uses, and the board's connections as plain C++:
//   - UART0 as two byte queues (host -> device, device -> host), with simavr's XON/XOFF flow
//     control on the device's receive FIFO (PtyBridge moves them to a pseudo-terminal);
//   - ADC0/ADC1 as pin voltages in mV (simavr quantises them as the chip would);
//   - OC1A (PB5, Arduino pin 11) measured by PulseMeter from the pin's edges at cycle resolution.
// Nothing here knows the protocol or the plant (HilRig adds those).

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

struct avr_t;
struct avr_irq_t;

namespace duav::hil {

/// Measures a PWM signal from its edges. Pure logic on (cycle, level) pairs, so that it is unit
/// tested with synthetic edges and fed by a simavr pin-change IRQ in the harness.
class PulseMeter {
 public:
  explicit PulseMeter(double cycles_per_us) : cycles_per_us_(cycles_per_us) {}

  /// The pin changed to `high` at `cycle`.
  void edge(std::uint64_t cycle, bool high);

  /// Width of the last complete high pulse, in us; empty before the first falling edge.
  std::optional<double> last_pulse_us() const { return last_pulse_us_; }
  /// Rising edge to rising edge of the last two pulses, in us; empty before the second pulse.
  std::optional<double> last_period_us() const { return last_period_us_; }
  /// Cycle of the last falling edge (the end of the last complete pulse).
  std::optional<std::uint64_t> last_fall_cycle() const { return last_fall_; }
  std::int64_t pulses() const { return pulses_; }

 private:
  double cycles_per_us_;
  std::optional<std::uint64_t> rise_;
  std::optional<std::uint64_t> previous_rise_;
  std::optional<std::uint64_t> last_fall_;
  std::optional<double> last_pulse_us_;
  std::optional<double> last_period_us_;
  std::int64_t pulses_ = 0;
};

class SimulatedBoard {
 public:
  static constexpr std::uint32_t kCpuHz = 16000000;  ///< the Mega's crystal
  static constexpr std::uint32_t kVccMv = 5000;      ///< USB-powered board: AVcc = AREF = 5 V
  static constexpr std::uint8_t kStackPaint = 0xA5;

  /// Loads `elf_path` onto a fresh atmega2560 core. Throws std::runtime_error.
  explicit SimulatedBoard(const std::string& elf_path);
  ~SimulatedBoard();
  SimulatedBoard(const SimulatedBoard&) = delete;
  SimulatedBoard& operator=(const SimulatedBoard&) = delete;

  /// Runs the core until its cycle counter reaches `cycle`. Throws std::runtime_error when the
  /// firmware stops (sleep with interrupts off, a crash).
  void run_until(std::uint64_t cycle);
  std::uint64_t cycle() const;
  double time_s() const { return static_cast<double>(cycle()) / kCpuHz; }
  static std::uint64_t cycles_from_us(double us) {
    return static_cast<std::uint64_t>(us * (kCpuHz / 1e6) + 0.5);
  }

  /// Calls `fn` every `period_us` of simulated time, from inside the simulation (at an exact
  /// cycle), starting one period from now.
  void every(std::uint32_t period_us, std::function<void()> fn);

  /// Sets the voltage on analog pin ADC<channel> (0 or 1), which the next conversion reads.
  /// The chip converts code = floor(V * 1024 / V_ref), clipped to 1023 (datasheet, "ADC
  /// Conversion Result"); simavr 1.6 takes integer mV and scales by 1023 instead of 1024, so the
  /// value handed to it is the integer mV that makes simavr produce the chip's code. Returns that
  /// code.
  std::uint16_t set_adc_volts(int channel, double volts);
  /// The code the ATmega2560's ADC converts `volts` to, with V_ref = AVcc = 5 V.
  static std::uint16_t adc_code(double volts);

  /// UART0, host side. Bytes queued here reach the device's receive FIFO as fast as its flow
  /// control allows; simavr then delivers them to the firmware at the programmed baud rate.
  void host_write(const std::uint8_t* data, std::size_t size);
  /// Bytes the firmware transmitted since the last call.
  std::vector<std::uint8_t> host_read();
  std::size_t host_pending() const { return to_device_.size(); }
  /// Simulated time of the last byte from the host (negative before any).
  double last_host_write_s() const { return last_host_write_s_; }

  /// Deepest stack the firmware has used since reset, in bytes: the free SRAM between the end
  /// of .bss and RAMEND is painted before the firmware starts, and this finds the lowest
  /// address the stack has overwritten.
  std::size_t stack_high_water_bytes() const;

  const PulseMeter& esc_signal() const { return meter_; }
  /// The simavr core itself, for what this class does not wrap (gdb stub, VCD traces, probes).
  avr_t* core() { return avr_; }
  /// Cycle of the last level change on OC1A (to tell a dead signal from a steady one).
  std::uint64_t esc_last_edge_cycle() const { return last_edge_cycle_; }

 private:
  static void on_esc_pin(avr_irq_t* irq, std::uint32_t value, void* param);
  static void on_uart_output(avr_irq_t* irq, std::uint32_t value, void* param);
  static void on_uart_xon(avr_irq_t* irq, std::uint32_t value, void* param);
  static void on_uart_xoff(avr_irq_t* irq, std::uint32_t value, void* param);
  static std::uint64_t on_timer(avr_t* avr, std::uint64_t when, void* param);
  void feed_uart();

  struct Periodic {
    SimulatedBoard* board;
    std::uint64_t period_cycles;
    std::function<void()> fn;
  };

  avr_t* avr_ = nullptr;
  void* firmware_ = nullptr;  // elf_firmware_t, kept alive for simavr's symbol table
  avr_irq_t* uart_input_ = nullptr;
  avr_irq_t* adc_[2] = {nullptr, nullptr};
  bool xon_ = true;
  std::deque<std::uint8_t> to_device_;
  std::vector<std::uint8_t> from_device_;
  double last_host_write_s_ = -1.0;
  std::uint32_t paint_start_ = 0;  ///< first SRAM address painted with kStackPaint
  PulseMeter meter_{kCpuHz / 1e6};
  std::uint64_t last_edge_cycle_ = 0;
  std::vector<std::unique_ptr<Periodic>> periodic_;
};

}  // namespace duav::hil
