/*
 * stm32f405_regs.h - the STM32F405 and Cortex-M4 registers this port uses, and no others.
 *
 * Written from the reference manual RM0090 (Rev 19; chapter numbers of that revision) and the Cortex-M4 programming manual PM0214
 * (Rev 10); section numbers are given at each block. No vendor header (CMSIS, LL, HAL) is used or
 * copied. Registers are accessed through volatile structs whose layout is checked with
 * _Static_assert against the offsets in the manuals, so a typo cannot shift a register silently.
 *
 * Only what the port needs is described: RCC, FLASH, PWR, GPIO, bxCAN, TIM2, TIM6, IWDG, DBGMCU,
 * and from the core NVIC, SCB, SysTick and FPU. Bit names follow the reference manual.
 */
#ifndef STM32F405_REGS_H
#define STM32F405_REGS_H

#include <stddef.h>
#include <stdint.h>

#define PCW_REG volatile uint32_t

/* ---- Memory map, RM0090 §2.3 Table 1 ------------------------------------------------------ */
#define STM32_TIM2_BASE   0x40000000u
#define STM32_TIM6_BASE   0x40001000u
#define STM32_IWDG_BASE   0x40003000u
#define STM32_CAN1_BASE   0x40006400u
#define STM32_CAN2_BASE   0x40006800u /* RM0090 Table 1: bxCAN2 */
#define STM32_PWR_BASE    0x40007000u
#define STM32_GPIOA_BASE  0x40020000u
#define STM32_GPIOB_BASE  0x40020400u
#define STM32_RCC_BASE    0x40023800u
#define STM32_FLASH_BASE  0x40023C00u
#define STM32_DBGMCU_BASE 0xE0042000u

/* ---- RCC, RM0090 §7.3 (STM32F405xx/07xx) --------------------------------------------------- */
typedef struct {
    PCW_REG CR;        /* 0x00 §7.3.1 */
    PCW_REG PLLCFGR;   /* 0x04 §7.3.2 */
    PCW_REG CFGR;      /* 0x08 §7.3.3 */
    PCW_REG CIR;       /* 0x0C §7.3.4 */
    PCW_REG AHB1RSTR;  /* 0x10 §7.3.5 */
    PCW_REG AHB2RSTR;  /* 0x14 */
    PCW_REG AHB3RSTR;  /* 0x18 */
    PCW_REG RESERVED0;
    PCW_REG APB1RSTR;  /* 0x20 §7.3.8 */
    PCW_REG APB2RSTR;  /* 0x24 */
    PCW_REG RESERVED1[2];
    PCW_REG AHB1ENR;   /* 0x30 §7.3.10 */
    PCW_REG AHB2ENR;   /* 0x34 */
    PCW_REG AHB3ENR;   /* 0x38 */
    PCW_REG RESERVED2;
    PCW_REG APB1ENR;   /* 0x40 §7.3.13 */
    PCW_REG APB2ENR;   /* 0x44 §7.3.14 */
    PCW_REG RESERVED3[10];
    PCW_REG BDCR;      /* 0x70 */
    PCW_REG CSR;       /* 0x74 §7.3.21 */
} stm32_rcc_t;
_Static_assert(offsetof(stm32_rcc_t, AHB1ENR) == 0x30u, "RCC_AHB1ENR offset");
_Static_assert(offsetof(stm32_rcc_t, APB1ENR) == 0x40u, "RCC_APB1ENR offset");
_Static_assert(offsetof(stm32_rcc_t, CSR) == 0x74u, "RCC_CSR offset");
#define STM32_RCC ((stm32_rcc_t *)STM32_RCC_BASE)

#define RCC_CR_HSION     (1u << 0)
#define RCC_CR_HSEON     (1u << 16)
#define RCC_CR_HSERDY    (1u << 17)
#define RCC_CR_HSEBYP    (1u << 18)
#define RCC_CR_CSSON     (1u << 19)
#define RCC_CR_PLLON     (1u << 24)
#define RCC_CR_PLLRDY    (1u << 25)
/* PLLCFGR: PLLM[5:0], PLLN[14:6], PLLP[17:16] (00 = /2), PLLSRC bit 22 (1 = HSE), PLLQ[27:24] */
#define RCC_PLLCFGR_PLLM_POS   0u
#define RCC_PLLCFGR_PLLN_POS   6u
#define RCC_PLLCFGR_PLLP_POS   16u
#define RCC_PLLCFGR_PLLSRC_HSE (1u << 22)
#define RCC_PLLCFGR_PLLQ_POS   24u
/* CFGR: SW[1:0], SWS[3:2], HPRE[7:4], PPRE1[12:10], PPRE2[15:13] */
#define RCC_CFGR_SW_MASK    0x3u
#define RCC_CFGR_SW_PLL     0x2u
#define RCC_CFGR_SWS_MASK   (0x3u << 2)
#define RCC_CFGR_SWS_PLL    (0x2u << 2)
#define RCC_CFGR_HPRE_DIV1  (0x0u << 4)
#define RCC_CFGR_PPRE1_DIV4 (0x5u << 10)
#define RCC_CFGR_PPRE2_DIV2 (0x4u << 13)
#define RCC_AHB1ENR_GPIOAEN (1u << 0)
#define RCC_AHB1ENR_GPIOBEN (1u << 1)
#define RCC_AHB1ENR_CCMDATARAMEN (1u << 20)
#define RCC_APB1ENR_TIM2EN  (1u << 0)
#define RCC_APB1ENR_TIM6EN  (1u << 4)
#define RCC_APB1ENR_CAN1EN  (1u << 25)
#define RCC_APB1ENR_CAN2EN  (1u << 26)
#define RCC_APB1ENR_PWREN   (1u << 28)
#define RCC_APB1RSTR_CAN1RST (1u << 25)
#define RCC_APB1RSTR_CAN2RST (1u << 26)
#define RCC_CSR_LSION       (1u << 0)
#define RCC_CSR_LSIRDY      (1u << 1)
#define RCC_CSR_RMVF        (1u << 24)
#define RCC_CSR_IWDGRSTF    (1u << 29)

/* ---- PWR, RM0090 §5.4.1 PWR_CR: VOS (bit 14) = 1 selects scale 1, needed for 168 MHz -------- */
typedef struct {
    PCW_REG CR;  /* 0x00 */
    PCW_REG CSR; /* 0x04 */
} stm32_pwr_t;
#define STM32_PWR ((stm32_pwr_t *)STM32_PWR_BASE)
#define PWR_CR_VOS (1u << 14)
#define PWR_CR_PVDE (1u << 4)
#define PWR_CR_PLS_POS 5u   /* PLS[7:5]: 0 = 2.0 V ... 7 = 2.9 V falling threshold (DS8626) */
#define PWR_CR_PLS_MASK (7u << 5)
#define PWR_CSR_PVDO (1u << 2) /* VDD below the threshold */

/* ---- EXTI, RM0090 §12.3: line 16 is the PVD output --------------------------------------- */
#define STM32_EXTI_BASE 0x40013C00u
typedef struct {
    PCW_REG IMR;   /* 0x00 */
    PCW_REG EMR;   /* 0x04 */
    PCW_REG RTSR;  /* 0x08 */
    PCW_REG FTSR;  /* 0x0C */
    PCW_REG SWIER; /* 0x10 */
    PCW_REG PR;    /* 0x14, rc_w1 */
} stm32_exti_t;
#define STM32_EXTI ((stm32_exti_t *)STM32_EXTI_BASE)
#define EXTI_LINE_PVD (1u << 16)

/* ---- FLASH, RM0090 §3 (Flash interface registers), FLASH_ACR ---------------------------- */
typedef struct {
    PCW_REG ACR; /* 0x00 */
} stm32_flash_t;
#define STM32_FLASH ((stm32_flash_t *)STM32_FLASH_BASE)
#define FLASH_ACR_LATENCY_MASK 0x7u
#define FLASH_ACR_PRFTEN (1u << 8)
#define FLASH_ACR_ICEN   (1u << 9)
#define FLASH_ACR_DCEN   (1u << 10)
#define FLASH_ACR_ICRST  (1u << 11)
#define FLASH_ACR_DCRST  (1u << 12)

/* ---- GPIO, RM0090 §8.4 --------------------------------------------------------------------- */
typedef struct {
    PCW_REG MODER;   /* 0x00 §8.4.1: 2 bits per pin, 10 = alternate function */
    PCW_REG OTYPER;  /* 0x04 §8.4.2 */
    PCW_REG OSPEEDR; /* 0x08 §8.4.3 */
    PCW_REG PUPDR;   /* 0x0C §8.4.4 */
    PCW_REG IDR;     /* 0x10 */
    PCW_REG ODR;     /* 0x14 */
    PCW_REG BSRR;    /* 0x18 */
    PCW_REG LCKR;    /* 0x1C */
    PCW_REG AFR[2];  /* 0x20 AFRL, 0x24 AFRH §8.4.9-10: 4 bits per pin */
} stm32_gpio_t;
_Static_assert(offsetof(stm32_gpio_t, AFR) == 0x20u, "GPIO_AFRL offset");
#define STM32_GPIOA ((stm32_gpio_t *)STM32_GPIOA_BASE)
#define STM32_GPIOB ((stm32_gpio_t *)STM32_GPIOB_BASE)
#define GPIO_MODE_AF 0x2u
#define GPIO_SPEED_HIGH 0x2u
#define GPIO_PULL_UP 0x1u

/* ---- bxCAN, RM0090 §32.9 ------------------------------------------------------------------- */
typedef struct {
    PCW_REG TIR;  /* §32.9.3 CAN_TIxR */
    PCW_REG TDTR; /* CAN_TDTxR */
    PCW_REG TDLR; /* CAN_TDLxR */
    PCW_REG TDHR; /* CAN_TDHxR */
} stm32_can_txmb_t;
typedef struct {
    PCW_REG RIR;  /* §32.9.3 CAN_RIxR */
    PCW_REG RDTR; /* CAN_RDTxR */
    PCW_REG RDLR; /* CAN_RDLxR */
    PCW_REG RDHR; /* CAN_RDHxR */
} stm32_can_fifomb_t;
typedef struct {
    PCW_REG FR1;
    PCW_REG FR2;
} stm32_can_filter_t;
typedef struct {
    PCW_REG MCR;  /* 0x000 §32.9.2 */
    PCW_REG MSR;  /* 0x004 */
    PCW_REG TSR;  /* 0x008 */
    PCW_REG RF0R; /* 0x00C */
    PCW_REG RF1R; /* 0x010 */
    PCW_REG IER;  /* 0x014 */
    PCW_REG ESR;  /* 0x018 */
    PCW_REG BTR;  /* 0x01C */
    PCW_REG RESERVED0[88];
    stm32_can_txmb_t TX[3];     /* 0x180 */
    stm32_can_fifomb_t RX[2];   /* 0x1B0 */
    PCW_REG RESERVED1[12];
    PCW_REG FMR;  /* 0x200 §32.9.4 */
    PCW_REG FM1R; /* 0x204 */
    PCW_REG RESERVED2;
    PCW_REG FS1R; /* 0x20C */
    PCW_REG RESERVED3;
    PCW_REG FFA1R; /* 0x214 */
    PCW_REG RESERVED4;
    PCW_REG FA1R; /* 0x21C */
    PCW_REG RESERVED5[8];
    stm32_can_filter_t FB[28]; /* 0x240 */
} stm32_can_t;
_Static_assert(offsetof(stm32_can_t, BTR) == 0x01Cu, "CAN_BTR offset");
_Static_assert(offsetof(stm32_can_t, TX) == 0x180u, "CAN_TI0R offset");
_Static_assert(offsetof(stm32_can_t, RX) == 0x1B0u, "CAN_RI0R offset");
_Static_assert(offsetof(stm32_can_t, FMR) == 0x200u, "CAN_FMR offset");
_Static_assert(offsetof(stm32_can_t, FA1R) == 0x21Cu, "CAN_FA1R offset");
_Static_assert(offsetof(stm32_can_t, FB) == 0x240u, "CAN_F0R1 offset");
_Static_assert(offsetof(stm32_can_t, FB[27].FR2) == 0x31Cu, "CAN_F27R2 offset");
#define STM32_CAN1 ((stm32_can_t *)STM32_CAN1_BASE)
#define STM32_CAN2 ((stm32_can_t *)STM32_CAN2_BASE) /* its filter registers are unused: CAN1's serve both */

#define CAN_MCR_INRQ  (1u << 0)
#define CAN_MCR_SLEEP (1u << 1)
#define CAN_MCR_TXFP  (1u << 2)
#define CAN_MCR_RFLM  (1u << 3)
#define CAN_MCR_NART  (1u << 4)
#define CAN_MCR_AWUM  (1u << 5)
#define CAN_MCR_ABOM  (1u << 6)
#define CAN_MCR_TTCM  (1u << 7)
#define CAN_MCR_RESET (1u << 15)
#define CAN_MCR_DBF   (1u << 16)
#define CAN_MSR_INAK  (1u << 0)
#define CAN_MSR_SLAK  (1u << 1)
#define CAN_MSR_ERRI  (1u << 2)
#define CAN_TSR_RQCP0 (1u << 0)
#define CAN_TSR_TXOK0 (1u << 1)
#define CAN_TSR_ABRQ0 (1u << 7)
#define CAN_TSR_RQCP1 (1u << 8)
#define CAN_TSR_ABRQ1 (1u << 15)
#define CAN_TSR_RQCP2 (1u << 16)
#define CAN_TSR_ABRQ2 (1u << 23)
#define CAN_TSR_CODE_POS 24u
#define CAN_TSR_TME0  (1u << 26)
#define CAN_TSR_TME_MASK (7u << 26)
#define CAN_RFR_FMP_MASK 0x3u
#define CAN_RFR_FULL  (1u << 3)
#define CAN_RFR_FOVR  (1u << 4)
#define CAN_RFR_RFOM  (1u << 5)
#define CAN_IER_TMEIE  (1u << 0)
#define CAN_IER_FMPIE0 (1u << 1)
#define CAN_IER_FOVIE0 (1u << 3)
#define CAN_IER_FMPIE1 (1u << 4)
#define CAN_IER_FOVIE1 (1u << 6)
#define CAN_IER_EWGIE  (1u << 8)
#define CAN_IER_EPVIE  (1u << 9)
#define CAN_IER_BOFIE  (1u << 10)
#define CAN_IER_LECIE  (1u << 11)
#define CAN_IER_ERRIE  (1u << 15)
#define CAN_ESR_EWGF  (1u << 0)
#define CAN_ESR_EPVF  (1u << 1)
#define CAN_ESR_BOFF  (1u << 2)
#define CAN_ESR_LEC_POS 4u
#define CAN_ESR_LEC_MASK (7u << 4)
#define CAN_ESR_TEC_POS 16u
#define CAN_ESR_REC_POS 24u
/* CAN_TIxR / CAN_RIxR: STID[31:21], EXID[20:3], IDE bit 2, RTR bit 1, TXRQ bit 0 */
#define CAN_TIR_TXRQ  (1u << 0)
#define CAN_XIR_RTR   (1u << 1)
#define CAN_XIR_IDE   (1u << 2)
#define CAN_XIR_STID_POS 21u
#define CAN_XIR_EXID_POS 3u
#define CAN_FMR_FINIT (1u << 0)
#define CAN_FMR_CAN2SB_POS 8u

/* ---- TIM2 (32-bit, RM0090 §18.4) and TIM6 (basic, §20.4) ---------------------------------- */
typedef struct {
    PCW_REG CR1;   /* 0x00 */
    PCW_REG CR2;   /* 0x04 */
    PCW_REG SMCR;  /* 0x08 */
    PCW_REG DIER;  /* 0x0C */
    PCW_REG SR;    /* 0x10 */
    PCW_REG EGR;   /* 0x14 */
    PCW_REG CCMR1; /* 0x18 */
    PCW_REG CCMR2; /* 0x1C */
    PCW_REG CCER;  /* 0x20 */
    PCW_REG CNT;   /* 0x24 */
    PCW_REG PSC;   /* 0x28 */
    PCW_REG ARR;   /* 0x2C */
} stm32_tim_t;
_Static_assert(offsetof(stm32_tim_t, CNT) == 0x24u, "TIMx_CNT offset");
_Static_assert(offsetof(stm32_tim_t, ARR) == 0x2Cu, "TIMx_ARR offset");
#define STM32_TIM2 ((stm32_tim_t *)STM32_TIM2_BASE)
#define STM32_TIM6 ((stm32_tim_t *)STM32_TIM6_BASE)
#define TIM_CR1_CEN  (1u << 0)
#define TIM_CR1_URS  (1u << 2)
#define TIM_CR1_ARPE (1u << 7)
#define TIM_DIER_UIE (1u << 0)
#define TIM_SR_UIF   (1u << 0)
#define TIM_EGR_UG   (1u << 0)

/* ---- IWDG, RM0090 §21.4 -------------------------------------------------------------------- */
typedef struct {
    PCW_REG KR;  /* 0x00 */
    PCW_REG PR;  /* 0x04 */
    PCW_REG RLR; /* 0x08 */
    PCW_REG SR;  /* 0x0C */
} stm32_iwdg_t;
#define STM32_IWDG ((stm32_iwdg_t *)STM32_IWDG_BASE)
#define IWDG_KEY_RELOAD 0xAAAAu
#define IWDG_KEY_ACCESS 0x5555u
#define IWDG_KEY_START  0xCCCCu
#define IWDG_SR_PVU (1u << 0)
#define IWDG_SR_RVU (1u << 1)

/* ---- DBGMCU, RM0090 §38.16.4 DBGMCU_APB1_FZ: stop IWDG and CAN1 while the core is halted ---- */
typedef struct {
    PCW_REG IDCODE;  /* 0x00 */
    PCW_REG CR;      /* 0x04 */
    PCW_REG APB1_FZ; /* 0x08 */
    PCW_REG APB2_FZ; /* 0x0C */
} stm32_dbgmcu_t;
#define STM32_DBGMCU ((stm32_dbgmcu_t *)STM32_DBGMCU_BASE)
#define DBGMCU_APB1_FZ_TIM2_STOP (1u << 0)
#define DBGMCU_APB1_FZ_TIM6_STOP (1u << 4)
#define DBGMCU_APB1_FZ_IWDG_STOP (1u << 12)
#define DBGMCU_APB1_FZ_CAN1_STOP (1u << 25)

/* ---- Cortex-M4 system control space, PM0214 §4 ---------------------------------------------- */
#define CM4_NVIC_ISER ((PCW_REG *)0xE000E100u)  /* §4.2.2 */
#define CM4_NVIC_ICER ((PCW_REG *)0xE000E180u)  /* §4.2.3 */
#define CM4_NVIC_ICPR ((PCW_REG *)0xE000E280u)  /* §4.2.5 */
#define CM4_NVIC_IPR  ((volatile uint8_t *)0xE000E400u) /* §4.2.7, one byte per IRQ */
#define CM4_SCB_VTOR  (*(PCW_REG *)0xE000ED08u) /* §4.4.4 */
#define CM4_SCB_AIRCR (*(PCW_REG *)0xE000ED0Cu) /* §4.4.5 */
#define CM4_SCB_SCR   (*(PCW_REG *)0xE000ED10u) /* §4.4.6 */
#define CM4_SCB_CCR   (*(PCW_REG *)0xE000ED14u) /* §4.4.7 */
#define CM4_SCB_CPACR (*(PCW_REG *)0xE000ED88u) /* §4.6.1: CP10/CP11 full access = 0xF << 20 */
#define CM4_FPU_FPCCR (*(PCW_REG *)0xE000EF34u) /* §4.6.2 */
#define CM4_SYST_CSR  (*(PCW_REG *)0xE000E010u) /* §4.5.1 */
#define CM4_SYST_RVR  (*(PCW_REG *)0xE000E014u)
#define CM4_SYST_CVR  (*(PCW_REG *)0xE000E018u)
#define CM4_CPACR_CP10_CP11_FULL (0xFu << 20)
#define CM4_FPCCR_ASPEN (1u << 31)
#define CM4_FPCCR_LSPEN (1u << 30)
#define CM4_AIRCR_VECTKEY (0x05FAu << 16)
#define CM4_AIRCR_SYSRESETREQ (1u << 2)
#define CM4_AIRCR_PRIGROUP_POS 8u
#define CM4_CCR_DIV_0_TRP (1u << 4)
#define CM4_CCR_STKALIGN (1u << 9)

/* STM32F405 interrupt numbers used here (RM0090 §12.2 Table 61). */
#define STM32_IRQ_PVD       1u
#define STM32_IRQ_CAN1_TX  19u
#define STM32_IRQ_CAN1_RX0 20u
#define STM32_IRQ_CAN1_RX1 21u
#define STM32_IRQ_CAN1_SCE 22u
#define STM32_IRQ_CAN2_TX  63u /* RM0090 Table 61 */
#define STM32_IRQ_CAN2_RX0 64u
#define STM32_IRQ_CAN2_RX1 65u
#define STM32_IRQ_CAN2_SCE 66u
#define STM32_IRQ_TIM6_DAC 54u
/* The device has 82 external interrupts (0..81, FPU last). */
#define STM32_IRQ_COUNT 82u

#endif /* STM32F405_REGS_H */
