// See board.hpp.
#include "board.hpp"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

extern "C" {
#include <simavr/avr_adc.h>
#include <simavr/avr_ioport.h>
#include <simavr/avr_uart.h>
#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>
#include <simavr/sim_io.h>
#include <simavr/sim_irq.h>
}

namespace duav::hil {

void PulseMeter::edge(std::uint64_t cycle, bool high) {
  if (high) {
    if (rise_) return;  // a repeated level report, not an edge
    if (previous_rise_) {
      last_period_us_ = static_cast<double>(cycle - *previous_rise_) / cycles_per_us_;
    }
    previous_rise_ = cycle;
    rise_ = cycle;
    return;
  }
  if (!rise_) return;  // low before any rising edge, or a repeated low
  last_pulse_us_ = static_cast<double>(cycle - *rise_) / cycles_per_us_;
  last_fall_ = cycle;
  rise_.reset();
  ++pulses_;
}

namespace {
// simavr logs to stdout by default, where the harness prints the terminal's path; its errors and
// warnings go to stderr instead, its chatter (section loading, UART set-up) nowhere.
void log_to_stderr(avr_t* /*avr*/, const int level, const char* format, va_list args) {
  if (level > LOG_WARNING) return;
  std::fputs("simavr: ", stderr);
  std::vfprintf(stderr, format, args);
}
void skip_sleep(avr_t* /*avr*/, avr_cycle_count_t /*how_long*/) {}
}  // namespace

SimulatedBoard::SimulatedBoard(const std::string& elf_path) {
  avr_global_logger_set(&log_to_stderr);
  auto* firmware = static_cast<elf_firmware_t*>(std::calloc(1, sizeof(elf_firmware_t)));
  if (firmware == nullptr) throw std::bad_alloc();
  firmware_ = firmware;
  if (elf_read_firmware(elf_path.c_str(), firmware) != 0) {
    throw std::runtime_error("cannot read the firmware ELF " + elf_path);
  }
  avr_ = avr_make_mcu_by_name("atmega2560");
  if (avr_ == nullptr) throw std::runtime_error("simavr has no atmega2560 core");
  if (avr_init(avr_) != 0) throw std::runtime_error("simavr could not initialise the atmega2560");
  // The ELF carries no .mmcu section (the firmware does not depend on simavr): the board's
  // values are set here, after avr_init and before loading, as simavr's own run_avr does.
  firmware->frequency = kCpuHz;
  firmware->vcc = firmware->avcc = firmware->aref = kVccMv;
  avr_load_firmware(avr_, firmware);
  // Paint the SRAM the firmware never allocates (from the end of .bss to RAMEND), so that the
  // stack's high-water mark can be read off after the run. The C runtime clears .bss and copies
  // .data only; nothing else touches this region but the stack.
  std::uint32_t bss_end = 0;
#if ELF_SYMBOLS
  for (std::uint32_t i = 0; i < firmware->symbolcount; ++i) {
    if (std::strcmp(firmware->symbol[i]->symbol, "__bss_end") == 0) {
      bss_end = firmware->symbol[i]->addr & 0xFFFFu;  // data addresses carry 0x800000 in ELF
    }
  }
#endif
  if (bss_end == 0 || bss_end > avr_->ramend) {
    throw std::runtime_error("the firmware ELF has no __bss_end symbol");
  }
  paint_start_ = bss_end;
  for (std::uint32_t a = paint_start_; a <= avr_->ramend; ++a) avr_->data[a] = kStackPaint;
  // While the firmware sleeps, simavr's default callback usleep()s for the sleeping time; the
  // harness paces the whole simulation to the wall clock itself, so sleeping is just skipped.
  avr_->sleep = &skip_sleep;
  avr_->frequency = kCpuHz;
  avr_->vcc = avr_->avcc = avr_->aref = kVccMv;

  // UART0: binary traffic, so no console echo; and no usleep() while the firmware polls UCSR0A,
  // which would slow the simulation for nothing (the harness paces it to real time itself).
  std::uint32_t flags = 0;
  avr_ioctl(avr_, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
  flags &= ~static_cast<std::uint32_t>(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
  avr_ioctl(avr_, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
  uart_input_ = avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
  avr_irq_register_notify(avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                          &SimulatedBoard::on_uart_output, this);
  avr_irq_register_notify(avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
                          &SimulatedBoard::on_uart_xon, this);
  avr_irq_register_notify(avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
                          &SimulatedBoard::on_uart_xoff, this);
  // Nothing reaches the receiver before the firmware enables it (simavr signals XON then).
  xon_ = false;

  adc_[0] = avr_io_getirq(avr_, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0);
  adc_[1] = avr_io_getirq(avr_, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC1);

  // OC1A is PB5: simavr's Timer1 drives the port pin, whose IRQ reports every level change.
  avr_irq_register_notify(avr_io_getirq(avr_, AVR_IOCTL_IOPORT_GETIRQ('B'), IOPORT_IRQ_PIN5),
                          &SimulatedBoard::on_esc_pin, this);
  if (uart_input_ == nullptr || adc_[0] == nullptr || adc_[1] == nullptr) {
    throw std::runtime_error("simavr's atmega2560 lacks UART0 or the ADC");
  }
}

SimulatedBoard::~SimulatedBoard() {
  if (avr_ != nullptr) {
    avr_terminate(avr_);
    std::free(avr_);
  }
  auto* firmware = static_cast<elf_firmware_t*>(firmware_);
  if (firmware != nullptr) {
    std::free(firmware->flash);
    std::free(firmware->eeprom);
    std::free(firmware->fuse);
    std::free(firmware->lockbits);
#if ELF_SYMBOLS
    for (std::uint32_t i = 0; i < firmware->symbolcount; ++i) std::free(firmware->symbol[i]);
    std::free(firmware->symbol);
#endif
    std::free(firmware);
  }
}

std::size_t SimulatedBoard::stack_high_water_bytes() const {
  // The stack grows down from RAMEND: below its deepest point the paint is intact. .noinit
  // (written at reset) sits right above .bss, far below, so a run of 16 painted bytes ends the
  // search before it.
  constexpr std::uint32_t kIntactRun = 16;
  std::uint32_t run = 0;
  for (std::uint32_t a = avr_->ramend; a >= paint_start_; --a) {
    run = avr_->data[a] == kStackPaint ? run + 1 : 0;
    if (run == kIntactRun) return avr_->ramend - (a + kIntactRun) + 1;
  }
  return avr_->ramend - paint_start_ + 1;
}

std::uint64_t SimulatedBoard::cycle() const {
  return avr_->cycle;
}

void SimulatedBoard::run_until(std::uint64_t cycle) {
  while (avr_->cycle < cycle) {
    const int state = avr_run(avr_);
    if (state == cpu_Done || state == cpu_Crashed) {
      throw std::runtime_error(state == cpu_Done
                                   ? "the firmware stopped (sleep with interrupts off)"
                                   : "the firmware crashed");
    }
  }
}

std::uint64_t SimulatedBoard::on_timer(avr_t* /*avr*/, std::uint64_t when, void* param) {
  auto* p = static_cast<Periodic*>(param);
  p->fn();
  return when + p->period_cycles;  // simavr takes the absolute cycle of the next call
}

void SimulatedBoard::every(std::uint32_t period_us, std::function<void()> fn) {
  auto p = std::make_unique<Periodic>();
  p->board = this;
  p->period_cycles = cycles_from_us(period_us);
  p->fn = std::move(fn);
  avr_cycle_timer_register(avr_, p->period_cycles, &SimulatedBoard::on_timer, p.get());
  periodic_.push_back(std::move(p));
}

std::uint16_t SimulatedBoard::adc_code(double volts) {
  const double vref = kVccMv * 1e-3;
  const double scaled = std::floor(std::clamp(volts, 0.0, vref) * 1024.0 / vref);
  return static_cast<std::uint16_t>(std::min(scaled, 1023.0));
}

std::uint16_t SimulatedBoard::set_adc_volts(int channel, double volts) {
  if (channel < 0 || channel > 1) throw std::out_of_range("ADC channel");
  const std::uint32_t code = adc_code(volts);
  // simavr: code = floor(mV * 1023 / Vref_mV). The mV interval that gives `code` is
  // [code Vref / 1023, (code + 1) Vref / 1023), 4.9 mV wide; its smallest integer is the ceiling.
  const std::uint32_t millivolts = (code * kVccMv + 1022u) / 1023u;
  avr_raise_irq(adc_[channel], millivolts);
  return static_cast<std::uint16_t>(code);
}

void SimulatedBoard::host_write(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return;
  last_host_write_s_ = time_s();
  to_device_.insert(to_device_.end(), data, data + size);
  feed_uart();
}

std::vector<std::uint8_t> SimulatedBoard::host_read() {
  std::vector<std::uint8_t> out;
  out.swap(from_device_);
  return out;
}

void SimulatedBoard::feed_uart() {
  // simavr's receiver holds a 64-byte FIFO and hands the firmware one byte per frame time
  // (cycles_per_byte from UBRR0), like the wire does; XOFF says that FIFO is full.
  while (xon_ && !to_device_.empty()) {
    const std::uint8_t byte = to_device_.front();
    to_device_.pop_front();
    avr_raise_irq(uart_input_, byte);
  }
}

void SimulatedBoard::on_esc_pin(avr_irq_t* /*irq*/, std::uint32_t value, void* param) {
  auto* self = static_cast<SimulatedBoard*>(param);
  self->last_edge_cycle_ = self->avr_->cycle;
  self->meter_.edge(self->avr_->cycle, value != 0);
}

void SimulatedBoard::on_uart_output(avr_irq_t* /*irq*/, std::uint32_t value, void* param) {
  static_cast<SimulatedBoard*>(param)->from_device_.push_back(static_cast<std::uint8_t>(value));
}

void SimulatedBoard::on_uart_xon(avr_irq_t* /*irq*/, std::uint32_t /*value*/, void* param) {
  auto* self = static_cast<SimulatedBoard*>(param);
  self->xon_ = true;
  self->feed_uart();
}

void SimulatedBoard::on_uart_xoff(avr_irq_t* /*irq*/, std::uint32_t value, void* param) {
  // simavr lowers XOFF and raises XON together when the FIFO runs empty; only XON refills it,
  // since refilling on XOFF = 0 as well would push into the FIFO that XON's refill then finds
  // full (a lost byte, reported as an overrun).
  if (value != 0) static_cast<SimulatedBoard*>(param)->xon_ = false;
}

}  // namespace duav::hil
